"""The core's control step on the Cortex-M targets, under qemu-system-arm.

    python -m sbms_tools.mcu_qemu --mcu-dir build/mcu --host-bin build/host/bin
        [--out build/mcu/qemu.json] [--md build/mcu/qemu.md]

Runs the self-test (tests/mcu/selftest.c) of each MCU build, build/mcu/<mcu>-<opt>/bin/
mcu-selftest.elf, on its MPS2 board (M7: mps2-an500, Cortex-M7 with the double-precision
FPU; M4F: mps2-an386, Cortex-M4 with the single-precision FPU) with semihosting for its
output and -icount shift=0 (one instruction = 1 ns of virtual time, so the 25 MHz SysTick
advances once every 40 instructions; the self-test measures that ratio on a loop of
known length), and the host build of the same self-test in the same precision
(bin/sbms-mcu-selftest, bin/sbms-mcu-selftest-float) and in double. Prints a table: the
instructions per call of sbms_dyn_eval (H*_q and c*) and sbms_ctrl_step (the whole law)
and the norm-wise relative differences of tau, c* and H*_q from the host's results; with
--out / --md writes them as JSON / Markdown. Exit status 1 if a run fails or its result
is not finite, 2 if qemu-system-arm is missing.
"""

import argparse
import json
import math
import shutil
import struct
import subprocess
import sys
from pathlib import Path

QEMU = "qemu-system-arm"

TARGETS = {
    "m7": {"machine": "mps2-an500", "cpu": "Cortex-M7", "real": "double"},
    "m4f": {"machine": "mps2-an386", "cpu": "Cortex-M4F", "real": "float"},
}
OPTS = ("O2", "Os")
QUANTITIES = ("tau", "tau_unsat", "cstar", "Hstar")


def qemu_argv(elf, machine):
    """The command line that runs a self-test ELF on an MPS2 board."""
    return [QEMU, "-M", machine, "-nographic", "-monitor", "none", "-serial", "none",
            "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel", str(elf)]


def parse(text):
    """The self-test's output as a dict: header, values (floats, from the exact bits),
    calib, counts, status."""
    out = {"header": {}, "values": {q: [] for q in QUANTITIES}, "counts": {}, "calib": None,
           "status": None, "saturated": None}
    for line in text.splitlines():
        w = line.split()
        if not w:
            continue
        if w[0] == "selftest":
            out["header"] = dict(kv.split("=", 1) for kv in w[1:])
        elif w[0] == "val" and len(w) >= 4:
            bits = w[3]
            if len(bits) == 16:
                v = struct.unpack(">d", bytes.fromhex(bits))[0]
            elif len(bits) == 8:
                v = struct.unpack(">f", bytes.fromhex(bits))[0]
            else:
                raise ValueError(f"bad value line: {line!r}")
            out["values"].setdefault(w[1], [])
            if int(w[2]) != len(out["values"][w[1]]):
                raise ValueError(f"value out of order: {line!r}")
            out["values"][w[1]].append(v)
        elif w[0] == "calib":
            kv = dict(x.split("=", 1) for x in w[1:])
            out["calib"] = {"spins": int(kv["spins"]), "ticks": int(kv["ticks"])}
        elif w[0] == "count":
            kv = dict(x.split("=", 1) for x in w[2:])
            out["counts"][w[1]] = {"calls": int(kv["calls"]), "ticks": int(kv["ticks"]),
                                   "insns_per_call": float(kv["insns_per_call"])}
        elif w[0] == "saturated":
            out["saturated"] = int(w[1])
        elif w[0] == "status":
            out["status"] = " ".join(w[1:])
    return out


def run_target(elf, machine, timeout_s=120.0):
    """Runs a self-test under qemu-system-arm; returns (parsed output, exit code, raw text)."""
    r = subprocess.run(qemu_argv(elf, machine), capture_output=True, text=True, timeout=timeout_s,
                       stdin=subprocess.DEVNULL)
    return parse(r.stdout), r.returncode, r.stdout + r.stderr


def run_host(prog, timeout_s=60.0):
    r = subprocess.run([str(prog)], capture_output=True, text=True, timeout=timeout_s)
    return parse(r.stdout), r.returncode, r.stdout + r.stderr


def rel(a, b):
    """Norm-wise relative difference max|a - b| / max|b| (0 for two empty lists)."""
    if len(a) != len(b):
        raise ValueError(f"sizes differ: {len(a)} vs {len(b)}")
    if not b:
        return 0.0
    den = max(abs(x) for x in b)
    return max(abs(x - y) for x, y in zip(a, b)) / max(den, 1e-300)


def compare(target, host):
    """{quantity: norm-wise relative difference} of two parsed outputs."""
    return {q: rel(target["values"][q], host["values"][q]) for q in QUANTITIES}


def finite(p):
    return all(math.isfinite(v) for q in QUANTITIES for v in p["values"][q]) and all(
        len(p["values"][q]) > 0 for q in QUANTITIES)


def collect(mcu_dir, host_bin):
    """Every build's run, with its differences from the host."""
    host = {"double": run_host(Path(host_bin) / "sbms-mcu-selftest")[0],
            "float": run_host(Path(host_bin) / "sbms-mcu-selftest-float")[0]}
    rows = []
    for mcu, t in TARGETS.items():
        for opt in OPTS:
            elf = Path(mcu_dir) / f"{mcu}-{opt}" / "bin" / "mcu-selftest.elf"
            if not elf.exists():
                rows.append({"build": f"{mcu}-{opt}", "error": f"{elf} not built (make mcu)"})
                continue
            p, rc, raw = run_target(elf, t["machine"])
            row = {"build": f"{mcu}-{opt}", "machine": t["machine"], "cpu": t["cpu"], "real": t["real"],
                   "exit_code": rc, "status": p["status"], "calib": p["calib"], "counts": p["counts"],
                   "saturated": p["saturated"], "finite": finite(p),
                   "rel_vs_host_same_precision": compare(p, host[t["real"]]),
                   "rel_vs_host_double": compare(p, host["double"])}
            if p["calib"] and p["calib"]["ticks"] > 0:
                row["insns_per_tick"] = 2.0 * p["calib"]["spins"] / p["calib"]["ticks"]
            if rc != 0 or p["status"] != "OK":
                row["error"] = raw[-2000:]
            rows.append(row)
    return rows


def table(rows):
    lines = ["| build | board (QEMU) | real | sbms_dyn_eval (H*, c*) instructions | sbms_ctrl_step instructions"
             " | tau vs host, same precision | tau vs host double | H* vs host double |",
             "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        if "counts" not in r:
            lines.append(f"| {r['build']} | - | - | - | - | - | - | {r.get('error', '')} |")
            continue
        c = r["counts"]

        def n(name):
            return f"{c[name]['insns_per_call']:,.0f}".replace(",", " ") if name in c else "-"
        s, d = r["rel_vs_host_same_precision"], r["rel_vs_host_double"]
        lines.append(f"| {r['build']} | {r['machine']} ({r['cpu']}) | {r['real']} | {n('dyn_eval')} |"
                     f" {n('ctrl_step')} | {s['tau']:.1e} | {d['tau']:.1e} | {d['Hstar']:.1e} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.mcu_qemu", description=__doc__.split("\n")[0])
    ap.add_argument("--mcu-dir", default="build/mcu")
    ap.add_argument("--host-bin", default="build/host/bin")
    ap.add_argument("--out")
    ap.add_argument("--md")
    a = ap.parse_args(argv)
    if shutil.which(QEMU) is None:
        print(f"mcu_qemu: {QEMU} is not installed (Debian: qemu-system-arm; make deps)", file=sys.stderr)
        return 2
    rows = collect(a.mcu_dir, a.host_bin)
    md = table(rows)
    print(md)
    if a.out:
        Path(a.out).write_text(json.dumps({"runs": rows}, indent=1) + "\n")
    if a.md:
        Path(a.md).write_text(md + "\n")
    bad = [r["build"] for r in rows if "error" in r or not r.get("finite")]
    if bad:
        print(f"mcu_qemu: failed: {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
