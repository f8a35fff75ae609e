"""The control step on the Cortex-M targets under qemu-system-arm, against the host.

The self-test (tests/mcu/selftest.c) of the M7 build (double, mps2-an500) and of the M4F
build (float, mps2-an386) prints tau, tau before saturation, c* and H*_q of table1 at a
fixed state as exact bits, and its instruction counts; the host build of the same source
is the reference. Checked: the target's results against the host's in the same precision
(double: 1e-12 norm-wise, rounding and libm differences only; float: 1e-5), the float
target against the host's double within the float error budget of the README (1e-4),
and the counting method itself: a loop of known length (2 instructions per turn) must
come out at 40 instructions per SysTick tick (-icount shift=0: 1 ns per instruction; the
MPS2's 25 MHz clock: 40 ns per tick) to 0.1 %.

Skipped where qemu-system-arm is not installed (make deps installs it) or the MCU builds
were not made (make mcu, part of make check where arm-none-eabi-gcc is installed).
Before: there was no self-test image (mcu-link.elf is a link test, not meant to run).
"""

import shutil
from pathlib import Path

import pytest

from sbms_tools import REPO_ROOT, mcu_qemu

MCU_DIR = REPO_ROOT / "build" / "mcu"
HOST_BIN = REPO_ROOT / "build" / "host" / "bin"

BUILDS = [(m, o) for m in mcu_qemu.TARGETS for o in mcu_qemu.OPTS]

pytestmark = pytest.mark.skipif(shutil.which(mcu_qemu.QEMU) is None, reason="qemu-system-arm not installed")

TOL_SAME = {"double": 1e-12, "float": 1e-5}
TOL_FLOAT_VS_DOUBLE = 1e-4


def elf(mcu, opt):
    return MCU_DIR / f"{mcu}-{opt}" / "bin" / "mcu-selftest.elf"


_host = {}


def host(real):
    if real not in _host:
        prog = HOST_BIN / ("sbms-mcu-selftest" if real == "double" else "sbms-mcu-selftest-float")
        if not prog.exists():
            pytest.skip(f"{prog} not built")
        p, rc, raw = mcu_qemu.run_host(prog)
        assert rc == 0 and p["status"] == "OK", raw
        assert p["header"]["real"] == real and p["header"]["board"] == "host"
        _host[real] = p
    return _host[real]


_target = {}


def target(mcu, opt):
    if (mcu, opt) not in _target:
        path = elf(mcu, opt)
        if not path.exists():
            pytest.skip(f"{path} not built (make mcu)")
        p, rc, raw = mcu_qemu.run_target(path, mcu_qemu.TARGETS[mcu]["machine"], timeout_s=60.0)
        assert rc == 0 and p["status"] == "OK", raw[-3000:]
        _target[(mcu, opt)] = p
    return _target[(mcu, opt)]


@pytest.mark.req("SBMS-CORE-015")
@pytest.mark.parametrize("mcu, opt", BUILDS)
def test_target_control_step_matches_the_host(mcu, opt):
    real = mcu_qemu.TARGETS[mcu]["real"]
    t, h = target(mcu, opt), host(real)
    assert t["header"] == {"board": "mps2", "real": real, "n": "6", "model": "table1"}
    assert t["saturated"] == 0 == h["saturated"]
    for q in mcu_qemu.QUANTITIES:
        assert len(t["values"][q]) == len(h["values"][q]) == (36 if q == "Hstar" else 6)
        d = mcu_qemu.rel(t["values"][q], h["values"][q])
        assert d <= TOL_SAME[real], f"{mcu}-{opt} {q}: {d:.3e} from the host's {real} result"
    if real == "float":
        for q in ("tau", "Hstar"):
            d = mcu_qemu.rel(t["values"][q], host("double")["values"][q])
            assert d <= TOL_FLOAT_VS_DOUBLE, f"{mcu}-{opt} {q}: {d:.3e} from the host's double result"


@pytest.mark.req("SBMS-CORE-015")
@pytest.mark.parametrize("mcu, opt", BUILDS)
def test_target_instruction_count_is_calibrated_and_plausible(mcu, opt):
    t = target(mcu, opt)
    c = t["calib"]
    assert c is not None and c["ticks"] > 0
    per_tick = 2.0 * c["spins"] / c["ticks"]
    assert abs(per_tick - 40.0) <= 0.04, f"{per_tick} instructions per tick (expected 40: -icount shift=0, 25 MHz)"
    ev, st = t["counts"]["dyn_eval"], t["counts"]["ctrl_step"]
    for k in (ev, st):
        assert k["calls"] == 64
        assert k["insns_per_call"] == pytest.approx(k["ticks"] * per_tick / k["calls"], rel=1e-3)
    # the law evaluates H* and c* and adds the PD terms, the products and the saturation:
    # more than dyn_eval, by less than a quarter of it
    assert ev["insns_per_call"] < st["insns_per_call"] < 1.25 * ev["insns_per_call"], (ev, st)
