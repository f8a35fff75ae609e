"""The FAULT rate that `make soak` compares a real-time run with
(soak.expected_fault_entries): the derivation against a direct simulation of the
controller's watchdog rule (FAULT at a cycle whose newest state is older than 3 periods;
one entry per run of lost states) on a lossy, jittery 1 kHz stream."""

import numpy as np
import pytest

from sbms_tools import soak


def simulate(n, p_drop, jitter_s, phase, T=1e-3, L=3e-3, seed=5):
    rng = np.random.default_rng(seed)
    r = np.arange(n) * T + rng.uniform(0, jitter_s, n)
    kept = r[rng.random(n) >= p_drop]
    kept.sort()
    entries = 0
    for a, b in zip(kept[:-1], kept[1:]):
        # cycles at phase + k T inside (a + L, b): at least one -> one FAULT entry
        lo = a + L
        if b <= lo:
            continue
        k = np.ceil((lo - phase) / T)
        if phase + k * T < b:
            entries += 1
    return entries


@pytest.mark.req("SBMS-FLT-005")
def test_expected_fault_entries_matches_a_simulated_watchdog():
    n, p, j = 400_000, 0.05, 0.0005
    for phase in (0.00025, 0.0001, 0.0007):
        expected, per_m = soak.expected_fault_entries(n, p, j, phase_s=phase)
        got = simulate(n, p, j, phase)
        # hand-derived: one loss never faults (gap < 2 T + J < L); four always do; two only
        # when the phase x lies between the jitters: (x / J)(1 - x / J)
        x = phase
        assert per_m[1] == 0.0 and per_m[4] == 1.0
        want2 = (x / j) * (1 - x / j) if x <= j else 0.0
        assert abs(per_m[2] - want2) < 0.01, (phase, per_m[2], want2)
        assert abs(got - expected) <= 4 * np.sqrt(expected) + 1, (phase, got, expected)
    # averaged over the phase: P(2 losses fault) = E[d+] / T = (J / 6) / T
    _, per_m = soak.expected_fault_entries(n, p, j)
    assert abs(per_m[2] - 1.0 / 12.0) < 0.005


@pytest.mark.req("SBMS-FLT-005")
def test_no_jitter_two_losses_never_fault_three_always():
    expected, per_m = soak.expected_fault_entries(10_000, 0.01, 0.0, phase_s=0.0004)
    assert per_m[2] == 0.0 and per_m[3] == 1.0
    # sum over m >= 3 of n (1 - p) p^m (1 - p) = n (1 - p) p^3
    assert abs(expected - 10_000 * 0.99 * 0.01 ** 3) < 1e-9
