"""The controller node's real-time set-up, as the kernel sees it, and its options.

In realtime mode the node locks its memory (mlockall) and pre-faults 256 KiB of stack;
--cpu N puts the loop's thread on CPU N alone and LCM's receive thread on the other CPUs;
--spin-us busy-waits the last microseconds before each deadline. What is checked comes
from /proc/<pid>/status of the running node (VmLck, the per-thread Cpus_allowed_list),
not from the node's own account; the summary's lateness histogram must count every cycle.
Bad values of the new options are one line naming the option, exit status 2.

Before: the node had no --cpu / --spin-us ("unrecognized option '--cpu'", exit 2 for every
case here) and locked its memory only with --sched-fifo.
"""

import json
import os
import subprocess
import time
from pathlib import Path

import pytest

from sbms_tools import rig

CTL = rig.BIN_DIR / "sbms-controller"
PROBE = rig.BIN_DIR / "sbms-rt-probe"

pytestmark = pytest.mark.skipif(not CTL.exists(), reason="not built")

needs_ns = pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")
two_cpus = pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")


def mlock_permitted():
    """mlockall of a whole process: root (CAP_IPC_LOCK) or no RLIMIT_MEMLOCK."""
    import resource
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_MEMLOCK)[0] == resource.RLIM_INFINITY


can_lock = pytest.mark.skipif(not mlock_permitted(), reason="mlockall not permitted here")


def status_fields(path):
    out = {}
    for line in Path(path).read_text().splitlines():
        k, _, v = line.partition(":")
        out[k] = v.strip()
    return out


def case_pinned(r, cpu):
    ctl = r.controller("--cpu", str(cpu), "--spin-us", "20", "--exit-after", "1.5")
    time.sleep(0.3)                      # the loop is running (ready comes after the set-up)
    pid = ctl.p.pid
    proc = status_fields(f"/proc/{pid}/status")
    threads = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        threads[task.name] = status_fields(task / "status")["Cpus_allowed_list"]
    ctl.wait(10.0)
    rep = ctl.report()
    return {"pid": pid, "vmlck_kb": int(proc["VmLck"].split()[0]), "threads": threads,
            "summary": rep["summary"], "stderr": ctl.stderr[-5:]}


def cpu_set(text):
    """"0-2,5" -> {0, 1, 2, 5}"""
    out = set()
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.update(range(int(a), int(b or a) + 1))
    return out


@pytest.mark.req("SBMS-RT-004")
@needs_ns
@two_cpus
@can_lock
def test_realtime_node_locks_its_memory_and_pins_the_loop_not_the_receive_thread():
    cpu = max(os.sched_getaffinity(0))
    res = rig.run_case(__file__, "case_pinned", cpu=cpu)
    # memory: locked by the kernel's account, at least the pre-faulted stack
    assert res["vmlck_kb"] >= 256, res
    # the loop's thread (the process's own tid) on CPU `cpu` alone; every other thread
    # (LCM's receive thread) on the other CPUs
    threads = res["threads"]
    assert len(threads) >= 2, f"expected LCM's receive thread too: {threads}"
    assert cpu_set(threads[str(res["pid"])]) == {cpu}, threads
    others = [cpu_set(v) for tid, v in threads.items() if tid != str(res["pid"])]
    assert all(cpu not in s and s for s in others), threads
    # the summary says what was applied, and its histogram counts every cycle
    s = res["summary"]
    assert s["mlock"] == "locked" and s["cpu"] == cpu and s["spin_us"] == 20, s
    assert s["stack_prefault_kib"] == 256
    # --exit-after 1.5 at 1 kHz: every deadline of the node's 1.5 s counted once, run or
    # skipped (a loaded host skips some; how many is its scheduler's, not asserted)
    # load-free: deadlines counted, run or skipped, within the node's own time
    assert 1499 <= s["cycles"] + s["cycles_skipped"] <= s["wall_s"] * 1000 + 2 and s["cycles"] >= 1, s
    h = s["lateness_hist_us"]
    # load-free: the histogram's shape
    assert len(h["counts"]) == len(h["edges_us"]) + 1
    # load-free: the histogram's counts
    assert sum(h["counts"]) == s["lateness_us"]["n"] == s["cycles"], s
    L = s["lateness_us"]
    # load-free: an order of the same samples' percentiles
    assert L["p50"] <= L["p90"] <= L["p99"] <= L["p999"] <= L["max"], L


def run(argv):
    return subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=30)


@pytest.mark.parametrize("extra, word", [
    (["--mode", "realtime", "--cpu", "1023"], "--cpu: '1023' is not a CPU this process may run on"),
    (["--mode", "realtime", "--cpu", "-1"], "--cpu: '-1' outside the range [0, 1023]"),
    (["--mode", "realtime", "--cpu", "0.5"], "--cpu: '0.5' is not a whole number"),
    (["--mode", "lockstep", "--spin-us", "10"], "--spin-us: needs --mode realtime"),
    (["--mode", "realtime", "--spin-us", "1000"], "--spin-us: '1000' must be below the period"),
    (["--mode", "realtime", "--rate", "2000", "--spin-us", "600"], "--spin-us: '600' must be below the period"),
    (["--mode", "realtime", "--spin-us", "-3"], "--spin-us: '-3' outside the range [0, 100000] us"),
])
@pytest.mark.req("SBMS-RT-004", "SBMS-NODE-001")
def test_bad_real_time_options_are_one_line_and_exit_2(extra, word):
    r = run([CTL, "--model", rig.MODEL, *extra])
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and word in lines[0], r.stderr


@pytest.mark.req("SBMS-RT-005")
@pytest.mark.skipif(not PROBE.exists(), reason="not built")
def test_probe_measures_a_bare_loop_with_the_same_settings():
    # 0.3 s at 1 kHz: 300 deadlines, every one counted once (sample or skipped)
    cpu = max(os.sched_getaffinity(0))
    r = run([PROBE, "--duration", "0.3", "--cpu", cpu, "--spin-us", "20"])
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["cpu"] == cpu and s["spin_us"] == 20 and s["stack_prefault_kib"] == 256
    # load-free: deadlines counted, run or skipped
    assert s["cycles"] + s["cycles_skipped"] in (299, 300), s
    # load-free: the histogram's counts
    assert sum(s["lateness_hist_us"]["counts"]) == s["cycles"]
    # the node's estimator (upper edge of a 1 % bin, capped by the max) against the exact
    # order statistic of the same rank
    for k in ("p50", "p99", "p999"):
        e, h = s["exact"][k], s["lateness_us"][k]
        # load-free: two estimators of the same samples
        assert e <= h + 1e-9 and h <= max(e * 1.0101, 0.0102), (k, e, h)
    assert run([PROBE, "--spin-us", "1000"]).returncode == 2
