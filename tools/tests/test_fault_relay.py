"""sbms-fault-relay at the node level, over UDP in a private namespace: what a subscriber on
the far side hears is what the relay says it delivered, a configured delay is honoured per
message, and the process allocates nothing per message (the heap calls of a 0.5 s and of a
2 s run are the same, counted by an LD_PRELOAD shim around malloc/calloc/realloc, LCM's
own receive path included)."""

import json
import os
import shutil
import signal
import subprocess
import threading
import time

import pytest

from sbms_tools import rig, sil_faults

RELAY = rig.BIN_DIR / "sbms-fault-relay"
pytestmark = [pytest.mark.skipif(not RELAY.exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace"),
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler for the shim")]

SHIM = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <unistd.h>
static unsigned long n;
static void *(*rm)(size_t); static void *(*rr)(void *, size_t); static void *(*rc)(size_t, size_t);
static char early[4096]; static size_t early_used;
void *malloc(size_t s) { if (!rm) rm = dlsym(RTLD_NEXT, "malloc"); __atomic_add_fetch(&n, 1, __ATOMIC_RELAXED); return rm(s); }
void *realloc(void *p, size_t s) { if (!rr) rr = dlsym(RTLD_NEXT, "realloc"); __atomic_add_fetch(&n, 1, __ATOMIC_RELAXED); return rr(p, s); }
void *calloc(size_t a, size_t b) {
    __atomic_add_fetch(&n, 1, __ATOMIC_RELAXED);
    if (!rc) {                      /* dlsym itself may calloc: serve it from a static block */
        if (early_used + a * b + 16 <= sizeof early) { void *p = early + early_used; early_used += (a * b + 15) & ~15UL; return p; }
        rc = dlsym(RTLD_NEXT, "calloc");
    }
    return rc(a, b);
}
static void (*rf)(void *);
void free(void *p) {
    if ((char *)p >= early && (char *)p < early + sizeof early) return;   /* the static block */
    if (!rf) rf = dlsym(RTLD_NEXT, "free");
    rf(p);
}
__attribute__((destructor)) static void done(void) { char b[64]; int k = snprintf(b, sizeof b, "HEAP_CALLS %lu\n", n); (void)!write(2, b, (size_t)k); }
"""

FAULTS = {"seed": 3, "transport": {"state": {"p_drop": 0.1, "p_duplicate": 0.1, "jitter_s": 0.0005},
                                   "command": {"delay_s": 0.002}}}


def udp_errors():
    """The namespace's UDP receive drops (/proc/net/snmp): full receive buffers, input errors."""
    with open("/proc/net/snmp") as f:
        rows = [ln.split() for ln in f if ln.startswith("Udp:")]
    return {k: int(v) for k, v in zip(rows[0][1:], rows[1][1:]) if k in ("InErrors", "RcvbufErrors")}


def case_relay(r, seconds, shim, faults_path):
    import lcm
    plant_url = r.url
    ctl_url = sil_faults.port_url(r.url, 2)
    far = lcm.LCM(ctl_url)
    heard = []
    far.subscribe(r.prefix + "SBMS_STATE", lambda ch, data: heard.append(len(data))).set_queue_capacity(rig.RIG_QUEUE)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            far.handle_timeout(20)
    th = threading.Thread(target=spin, daemon=True)
    th.start()
    env = dict(os.environ, LD_PRELOAD=shim)
    p = subprocess.Popen([str(RELAY), "--plant-url", plant_url, "--controller-url", ctl_url, "--prefix", r.prefix,
                          "--faults", faults_path], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    assert "ready" in line, line
    snmp0 = udp_errors()
    sent_at = {}
    n = int(seconds * 1000)
    t0 = rig.mono_s()
    for k in range(n):
        while rig.mono_s() < t0 + k * 1e-3:
            time.sleep(0.0002)
        r.publish_state(k, k * 1000, [0.0] * 6)
        cmd = r.command_t()
        cmd.utime, cmd.seq, cmd.state_seq, cmd.n = k, k, k, 6
        cmd.tau = [0.0] * 12
        sent_at[k] = rig.mono_s()
        far.publish(r.prefix + "SBMS_COMMAND", cmd.encode())
    time.sleep(0.1)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=10)
    stop.set()
    th.join(timeout=1)
    kernel_drops = sum(v - snmp0[k] for k, v in udp_errors().items())
    summary = json.loads([ln for ln in out.splitlines() if ln.startswith("{")][-1])
    heap = [int(ln.split()[1]) for ln in err.splitlines() if ln.startswith("HEAP_CALLS")]
    delays = [t - sent_at[m.seq] for t, m in r.commands if m.seq in sent_at]
    return {"summary": summary, "heap_calls": heap[-1] if heap else None, "states_heard": len(heard),
            "kernel_drops": kernel_drops,
            "commands_heard": len(r.commands), "delays": sorted(delays), "n": n}


@pytest.mark.req("SBMS-FLT-004")
def test_relay_delivers_what_it_counts_delays_each_message_and_allocates_nothing_per_message(tmp_path):
    shim = tmp_path / "heapcount.so"
    src = tmp_path / "heapcount.c"
    src.write_text(SHIM)
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", "-o", str(shim), str(src), "-ldl"], check=True)
    fpath = tmp_path / "faults.json"
    fpath.write_text(json.dumps(FAULTS))
    short = rig.run_case(__file__, "case_relay", timeout_s=60, seconds=0.5, shim=str(shim), faults_path=str(fpath))
    long = rig.run_case(__file__, "case_relay", timeout_s=60, seconds=2.0, shim=str(shim), faults_path=str(fpath))
    for res in (short, long):
        inj = res["summary"]["injector"]
        st = next(v for k, v in inj.items() if k.endswith("SBMS_STATE"))
        cm = next(v for k, v in inj.items() if k.endswith("SBMS_COMMAND"))
        assert st["delivered"] == st["sent"] - st["dropped"] + st["duplicated"]
        assert cm["delivered"] == cm["sent"]
        # what was published and not heard (by the relay, or on the far side) the kernel
        # dropped, for a full receive buffer of a receiver the host's load kept from reading
        # (0 on an unloaded host; the receivers' LCM queues hold minutes of it, rig.RIG_QUEUE);
        # every message is accounted for
        lost = ((res["n"] - st["sent"]) + (res["n"] - cm["sent"]) + (st["delivered"] - res["states_heard"])
                + (cm["delivered"] - res["commands_heard"]))
        print(f"lost {lost}, kernel drops {res['kernel_drops']}")
        assert 0 <= lost <= res["kernel_drops"], (lost, res["kernel_drops"], st, cm)
        assert res["states_heard"] <= st["delivered"] and res["commands_heard"] <= cm["delivered"]
        # every command held for its 2 ms by the relay's own account (the seeded channel's
        # delay, not a clock), and none heard early; how late the receiver hears them is the
        # host's load as much as the relay's (printed, with the relay's own lateness)
        assert cm["mean_delay_us"] == pytest.approx(2000.0), cm
        d = res["delays"]
        print(f"commands heard {d[len(d) // 2] * 1e3:.2f} ms (median), {d[-1] * 1e3:.2f} ms (max) after they "
              f"were sent; relay late by {cm['late_us_mean']:.0f} us (mean), {cm['late_us_max']} us (max)")
        assert d[0] >= 0.0019, d[:3]                         # never early
    # four times the traffic, the same heap calls (all made at start-up)
    assert short["heap_calls"] is not None and short["heap_calls"] == long["heap_calls"], \
        (short["heap_calls"], long["heap_calls"])
