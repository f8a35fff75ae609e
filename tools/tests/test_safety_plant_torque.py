"""The plant node over UDP saturates absurd torques instead of applying them (or dying).

Fault: every command of a lockstep run asks 1e6 N m (50 000x table1's 20 N m limit), or a
finite 1e300 N m, on every joint. Expected: sbms-plant runs to its duration (exit 0),
applies at most the limit (summary tau_applied_max_Nm = 20), flags every state after a
saturated interval (state_t.flags bit 3), counts the saturated steps, and keeps the
energy balance T - T0 = W with the work of the applied torque.
"""

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-plant").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

SATURATED = 1 << 3


def case_big_torque(r, tau=1e6, exchanges=50):
    p = r.plant("--duration", str(exchanges * 1e-3), mode="lockstep")
    for k in range(exchanges):
        if r.wait_for("SBMS_STATE", lambda m, k=k: m.seq == k, 2.0) is None:
            break  # the plant stopped answering: its exit and stderr say why
        r.publish_command([tau if j % 2 == 0 else -tau for j in range(6)], seq=k, state_seq=k)
    code = p.wait(10.0)
    states = [m for _, m in r.states]
    return {"exit": code, "flags": [m.flags for m in states],
            "qd_max": max(max(abs(x) for x in m.qd[:6]) for m in states)}


@pytest.mark.parametrize("tau", [1e6, 1e300])
@pytest.mark.req("SBMS-PLT-004")
def test_absurd_torque_is_saturated_at_the_model_limit(tau):
    res = rig.run_case(__file__, "case_big_torque", tau=tau)
    s = res["processes"]["plant"]["summary"] or {}
    plant = res["processes"]["plant"]
    assert res["exit"] == 0 and s["stop"] == "duration", (res["exit"], s.get("stop"), plant["stderr_tail"])
    assert s["steps"] == 50 and s["commands_applied"] == 50
    assert s["tau_applied_max_Nm"] == 20.0
    assert s["torque_saturated_steps"] == 50
    # states 1..50 each follow a saturated interval
    assert all(f & SATURATED for f in res["flags"][1:]), res["flags"]
    assert res["qd_max"] < 20.0, res["qd_max"]  # 20 N m for 50 ms; 1e6 N m would give ~1e5 rad/s
    assert s["energy_balance_error_J"] <= 1e-9
