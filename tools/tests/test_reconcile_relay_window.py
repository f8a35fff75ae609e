"""The plant's command balance across the relay (reconcile.py, _commands_while_plant_ran):
the commands the plant-side logger heard between the plant's first and last state must be
what the plant counted. Before, the window was a wall-clock one ([first state, last state
+ 0.5 ms] on the logger's timestamps) and took in the commands answering no state
(state_seq < 0, sent before the controller had a state): a real-time run over a loaded
host came out "+7 unaccounted" (make sil SIL_SCENARIO=net_drop: 9 such commands, 2 of them
inside the window), and -1..-3 was common from commands answering the final state. Now:
the log's order, without the no-state commands, which the plant counts apart
(commands_no_state); 60 recorded relay runs balance to 0."""

from pathlib import Path

import pytest

from sbms_tools import reconcile
from sbms_tools.lcmlog import import_types

GEN_PY = Path(__file__).resolve().parents[2] / "build" / "host" / "gen" / "py"
pytestmark = pytest.mark.skipif(not (GEN_PY / "sbms" / "state_t.py").exists(), reason="LCM types not generated (make)")


@pytest.mark.req("SBMS-SIL-003", "SBMS-SIL-006")
def test_plant_window_counts_in_log_order_without_no_state_commands(tmp_path):
    import lcm
    types = import_types(GEN_PY)
    path = tmp_path / "x.plant-side.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    t = [0]

    def put(kind, seq):
        t[0] += 1000
        m = types[kind]()
        if kind == "SBMS_COMMAND":
            m.state_seq = seq
        else:
            m.seq = seq
        log.write_event(t[0], "P_" + kind, m.encode())

    for _ in range(3):
        put("SBMS_COMMAND", -1)        # before the plant's first state, answering none
    put("SBMS_STATE", 0)
    put("SBMS_COMMAND", -1)            # sent before the controller had a state, heard after
    for k in range(1, 6):
        put("SBMS_COMMAND", k - 1)     # the answers to states 0..4
        put("SBMS_STATE", k)
    t[0] += 100                        # 0.1 ms after the final state: the plant has ended
    put("SBMS_COMMAND", 5)
    log.close()
    # the plant counted 10 received: 5 answers, 4 no-state, 1 after its end
    assert reconcile._commands_while_plant_ran(path, "P_", GEN_PY) == 5
