"""Every LCM handle a node creates is destroyed on every way out, the start-up failures
after lcm_create included.

Fault and count: tests/shim/lcm_fail.c, preloaded into the built node, fails one call
(sched_setaffinity, lcm_get_fileno, lcm_subscribe) from its N+1-th on and, with
SBMS_LCM_COUNT=FILE, writes at exit how many handles lcm_create made and lcm_destroy
released. The nodes run alone on memq:// (no traffic between processes).

The case that leaked: sbms-controller --cpu C --telemetry-url URL whose loop's CPU cannot
be set once LCM exists (the second sched_setaffinity: the first one only moves the process
off C, before LCM starts) destroyed the main handle but not the telemetry one (before the
fix: lcm_create 2, lcm_destroy 1). sbms-lcm-log with a subscription refused on its second
URL released neither handle (lcm_create 2, lcm_destroy 0).
"""

import os
import subprocess

import pytest

from sbms_tools import BIN_DIR, rig

SHIM = BIN_DIR.parent / "lib" / "liblcm_fail.so"
CONTROLLER = BIN_DIR / "sbms-controller"
PLANT = BIN_DIR / "sbms-plant"
LCM_LOG = BIN_DIR / "sbms-lcm-log"
MODEL = rig.MODEL

pytestmark = [pytest.mark.skipif(not all(p.exists() for p in (SHIM, CONTROLLER, PLANT, LCM_LOG)),
                                 reason="not built (make all tests)")]


def run_counted(tmp_path, argv, spec):
    """Runs argv with the shim; (status, stderr lines, {"lcm_create": N, "lcm_destroy": M})."""
    counts = tmp_path / "counts.txt"
    env = {**os.environ, "LD_PRELOAD": str(SHIM), "SBMS_LCM_FAIL": spec, "SBMS_LCM_COUNT": str(counts)}
    r = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=30, env=env)
    words = counts.read_text().split()
    return r.returncode, r.stderr.splitlines(), {words[i]: int(words[i + 1]) for i in range(0, len(words), 2)}


def _cpu_and_spec():
    """A CPU this process may use, and the spec that fails the node's second
    sched_setaffinity (the only one when C is the only CPU: the first call is skipped)."""
    allowed = sorted(os.sched_getaffinity(0))
    return allowed[0], f"sched_setaffinity:{1 if len(allowed) > 1 else 0}"


@pytest.mark.req("SBMS-NODE-011")
def test_controller_cpu_setup_failure_after_lcm_releases_both_handles(tmp_path):
    cpu, spec = _cpu_and_spec()
    st, err, n = run_counted(tmp_path, [CONTROLLER, "--model", MODEL, "--lcm-url", "memq://",
                                        "--telemetry-url", "memq://", "--mode", "realtime",
                                        "--cpu", str(cpu)], spec)
    assert st == 1, err
    assert f"sbms-controller: sched_setaffinity (CPU {cpu}): Invalid argument" in err, err
    assert n == {"lcm_create": 2, "lcm_destroy": 2}, n


@pytest.mark.req("SBMS-NODE-011")
@pytest.mark.parametrize("spec, handles, line", [
    ("lcm_get_fileno:0", 2, "sbms-controller: lcm_get_fileno failed: LCM gave no file descriptor"),
    ("lcm_subscribe:0", 1, "sbms-controller: cannot subscribe (prefix too long?)"),
    ("lcm_subscribe:1", 1, "sbms-controller: cannot subscribe (prefix too long?)"),
])
def test_controller_lcm_start_failures_release_every_handle(tmp_path, spec, handles, line):
    st, err, n = run_counted(tmp_path, [CONTROLLER, "--model", MODEL, "--lcm-url", "memq://",
                                        "--telemetry-url", "memq://"], spec)
    assert st == 1, err
    assert line in err, err
    # the telemetry handle is made after the subscriptions: none when they failed
    assert n == {"lcm_create": handles, "lcm_destroy": handles}, n


@pytest.mark.req("SBMS-NODE-011", "SBMS-NODE-004")
def test_controller_and_plant_normal_exit_release_every_handle(tmp_path):
    st, err, n = run_counted(tmp_path, [CONTROLLER, "--model", MODEL, "--lcm-url", "memq://",
                                        "--telemetry-url", "memq://", "--exit-after", "0.2"], "")
    assert st == 0, err
    assert n == {"lcm_create": 2, "lcm_destroy": 2}, n
    st, err, n = run_counted(tmp_path, [PLANT, "--model", MODEL, "--lcm-url", "memq://",
                                        "--mode", "realtime", "--duration", "0.05"], "")
    assert st == 0, err
    assert n == {"lcm_create": 1, "lcm_destroy": 1}, n


@pytest.mark.req("SBMS-NODE-011")
@pytest.mark.parametrize("node, line", [
    (PLANT, "sbms-plant: cannot create LCM for 'memq://'"),
    (CONTROLLER, "sbms-controller: cannot create LCM for 'memq://'"),
])
def test_node_without_lcm_says_so_through_its_log_and_exits_1(tmp_path, node, line):
    # the line goes through the log ring, which must be drained before the exit
    st, err, n = run_counted(tmp_path, [node, "--model", MODEL, "--lcm-url", "memq://"], "lcm_create:0")
    assert st == 1, err
    assert line in err, err
    assert n == {"lcm_create": 0, "lcm_destroy": 0}, n


@pytest.mark.req("SBMS-NODE-011")
def test_plant_refused_subscription_releases_its_handle(tmp_path):
    st, err, n = run_counted(tmp_path, [PLANT, "--model", MODEL, "--lcm-url", "memq://"], "lcm_subscribe:0")
    assert st == 1, err
    assert n == {"lcm_create": 1, "lcm_destroy": 1}, n


@pytest.mark.req("SBMS-NODE-011")
def test_lcm_log_refused_second_subscription_releases_both_handles(tmp_path):
    log = tmp_path / "x.lcmlog"
    st, err, n = run_counted(tmp_path, [LCM_LOG, "--lcm-url", "memq://", "--lcm-url", "memq://", log],
                             "lcm_subscribe:1")
    assert st == 1, err
    assert "sbms-lcm-log: cannot listen to '.*' on memq://" in err, err
    assert n == {"lcm_create": 2, "lcm_destroy": 2}, n
    assert log.exists() and log.stat().st_size == 0     # created, closed, nothing in it
