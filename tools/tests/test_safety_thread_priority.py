"""The controller's real-time priority reaches every thread of the node, LCM's receive
thread included (LCM starts it when the node subscribes; threads inherit the policy of
the thread that creates them, so the policy must be set before), but the log ring's
drain thread ("sbms-log", firmware/platform/sbms_logq.h), which is SCHED_OTHER on purpose: it
may block in write on a stderr nobody drains and must never compete with the loop.

Before: only the main thread ran SCHED_FIFO; LCM's receive thread stayed SCHED_OTHER.
Skipped where SCHED_FIFO is not permitted.
"""

import os
import time
from pathlib import Path

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

SCHED_FIFO = 1


def fifo_permitted():
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except (PermissionError, OSError):
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


def case_threads(r):
    ctl = r.controller("--sched-fifo", "--fifo-prio", "10")
    rig.stream_states(r, [0.0] * 6, 50)
    time.sleep(0.05)
    pid = ctl.p.pid
    policies = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        stat = (task / "stat").read_text()
        fields = stat[stat.rindex(")") + 2:].split()
        policies[task.name] = (int(fields[39 - 2]), int(fields[40 - 2]),   # rt_priority, policy
                               (task / "comm").read_text().strip())
    return {"policies": policies, "stderr": ctl.stderr[-3:]}


@pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here")
@pytest.mark.req("SBMS-NODE-003", "SBMS-LOG-004")
def test_every_thread_of_the_controller_runs_at_the_loop_priority():
    res = rig.run_case(__file__, "case_threads")
    pol = res["policies"]
    log = {tid: v for tid, v in pol.items() if v[2] == "sbms-log"}
    assert len(log) == 1, f"expected one log drain thread: {pol}"
    assert [(prio, policy) for prio, policy, _ in log.values()] == [(0, 0)], log   # SCHED_OTHER
    rt = {tid: v for tid, v in pol.items() if tid not in log}
    assert len(rt) >= 2, f"expected LCM's receive thread too: {pol}"
    for tid, (prio, policy, name) in rt.items():
        assert policy == SCHED_FIFO and prio == 10, (tid, name, prio, policy, res["stderr"])
