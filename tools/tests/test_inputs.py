"""Bad input and logs: sbms-eval's memory report, the loggers' write checks and drain,
sequence gaps in the logger's summary, and `python -m sbms_tools.sil`'s option checks."""

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import two_links_with
from sbms_tools import BIN_DIR, REPO_ROOT, rig, sil

BIN = Path(os.environ.get("SBMS_TEST_BIN") or BIN_DIR)
TABLE1 = REPO_ROOT / "models" / "table1.json"
GOOD = b'{"q":[0,0,0,0,0,0]}\n'


# ---- sbms-eval: out of memory is reported as such -----------------------------------------

def _eval_limited(limit_bytes, data):
    def pre():
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
    r = subprocess.run([BIN / "sbms-eval", "--model", TABLE1], input=data, capture_output=True,
                       preexec_fn=pre, timeout=30)
    return r.returncode, r.stdout.decode().splitlines()


@pytest.mark.req("SBMS-IF-002")
def test_eval_reports_out_of_memory_on_a_line_not_invalid_json():
    # arrange: the smallest address-space limit (16 kB steps) under which a good line is
    # evaluated, then a line within the length limit whose parse tree needs ~2 MB more
    # (21 000 empty arrays: one cJSON node each)
    lo, hi = 1 << 20, 256 << 20
    while hi - lo > 16384:
        mid = (lo + hi) // 2
        if _eval_limited(mid, GOOD)[0] == 0:
            hi = mid
        else:
            lo = mid
    heavy = b'{"q":[' + b",".join([b"[]"] * 21000) + b"]}\n"
    assert len(heavy) < 65536

    rc, lines = _eval_limited(hi, GOOD + heavy + GOOD)

    # the heavy line: out of memory, said so; the lines around it still evaluated
    assert rc == 1
    assert len(lines) == 3
    assert lines[1] == '{"error":"out of memory"}'
    assert "Hstar" in json.loads(lines[0]) and "Hstar" in json.loads(lines[2])
    # and with memory enough it is the size error it really is
    rc, lines = _eval_limited(hi + (16 << 20), GOOD + heavy)
    assert json.loads(lines[1])["error"] == "q: wrong size (expected 6 numbers, got 21000)"


# ---- the loggers: every write checked, drained on SIGTERM, seq gaps reported --------------

def _logger(r, path, *extra):
    """sbms-lcm-log on the rig's URL and channels (SBMS_TEST_BIN may name another build)."""
    return r.start("logger", [BIN / "sbms-lcm-log", "--lcm-url", r.url, "--channel", r.prefix + ".*",
                              *extra, path])


def _stop(p):
    """SIGTERM at once, as sil.py does; returns (exit status, summary dict, stderr text)."""
    p.p.send_signal(signal.SIGTERM)
    rc = p.wait(15.0)
    rep = p.report()
    return rc, rep["summary"] or {}, "\n".join(p.stderr)


def case_logger_full_disk(r):
    p = _logger(r, "/dev/full")
    for k in range(20):
        r.publish_state(k, 1000 * k, [0.0] * 6)
    time.sleep(0.3)                         # received and written into the buffer
    rc, summ, err = _stop(p)
    return {"rc": rc, "summary": summ, "stderr": err}


@pytest.mark.req("SBMS-LOG-001")
def test_lcm_log_to_a_full_disk_exits_1_and_counts_nothing_written():
    res = rig.run_case(__file__, "case_logger_full_disk", timeout_s=60)
    assert res["rc"] == 1
    assert res["summary"]["received"] == 20
    assert res["summary"]["events"] == 0
    assert res["summary"]["complete"] is False
    assert "write failed (No space left on device): 20 of 20 events lost" in res["stderr"]


def _count_events(path):
    """Events in an LCM event log, counted from the raw format (sync word, then lengths)."""
    data = Path(path).read_bytes()
    n, off = 0, 0
    while off + 28 <= len(data):
        assert data[off:off + 4] == b"\xed\xa1\xda\x01"
        clen = int.from_bytes(data[off + 20:off + 24], "big")
        dlen = int.from_bytes(data[off + 24:off + 28], "big")
        off += 28 + clen + dlen
        n += 1
    assert off == len(data)
    return n


def case_logger_drain(r, log, count):
    path = log
    p = _logger(r, path)
    # the logger frozen while the burst arrives: every message waits in its socket, then
    # SIGTERM reaches it the moment it runs again (as when sil.py stops it right after a
    # burst while it is behind)
    p.p.send_signal(signal.SIGSTOP)
    for k in range(count):
        r.publish_state(k, 1000 * k, [0.0] * 6)
    time.sleep(0.05)
    p.p.send_signal(signal.SIGTERM)
    p.p.send_signal(signal.SIGCONT)
    rc = p.wait(15.0)
    rep = p.report()
    summ, err = rep["summary"] or {}, "\n".join(p.stderr)
    return {"rc": rc, "summary": summ, "stderr": err, "logged": _count_events(path)}


@pytest.mark.req("SBMS-LOG-002")
def test_lcm_log_drains_what_is_in_flight_when_stopped(tmp_path):
    # 1000 states of ~330 bytes (~1 MB with the kernel's overhead) fit the 4 MiB receive
    # buffer the rig's URL asks for
    res = rig.run_case(__file__, "case_logger_drain", timeout_s=60, log=str(tmp_path / "d.lcmlog"),
                       count=1000)
    assert res["logged"] == 1000, res
    assert res["summary"]["events"] == 1000
    assert res["rc"] == 0


def case_logger_seq(r, log):
    path = log
    p = _logger(r, path)
    for k in list(range(0, 50)) + list(range(60, 100)):     # 10 states never sent
        r.publish_state(k, 1000 * k, [0.0] * 6)
    for k in (0, 1, 2, 2, 5):                                # a duplicate, then 2 missing
        r.publish_command([0.0] * 6, seq=k, state_seq=k)
    time.sleep(0.3)
    rc, summ, err = _stop(p)
    return {"rc": rc, "summary": summ, "stderr": err}


@pytest.mark.req("SBMS-LOG-003")
def test_lcm_log_reports_seq_gaps_per_channel(tmp_path):
    res = rig.run_case(__file__, "case_logger_seq", timeout_s=60, log=str(tmp_path / "s.lcmlog"))
    seq = res["summary"]["seq"]
    st = [v for k, v in seq.items() if k.endswith("SBMS_STATE")][0]
    cmd = [v for k, v in seq.items() if k.endswith("SBMS_COMMAND")][0]
    assert (st["type"], st["received"], st["first"], st["last"], st["missing"], st["reordered"]) == \
        ("state_t", 90, 0, 99, 10, 0)
    assert (cmd["type"], cmd["received"], cmd["last"], cmd["missing"], cmd["reordered"]) == \
        ("command_t", 5, 5, 2, 1)
    assert res["summary"]["seq_missing"] == 12
    assert res["summary"]["complete"] is False
    assert res["rc"] == 1
    assert "12 messages missing" in res["stderr"]


@pytest.mark.req("SBMS-LOG-001")
def test_sil_inproc_log_to_a_full_disk_exits_1_and_says_so():
    # a short run: every event fits the stdio buffer, only the final flush can fail
    r = subprocess.run([BIN / "sbms-sil", "--model", TABLE1, "--duration", "0.002", "--log", "/dev/full"],
                       capture_output=True, text=True, timeout=30)
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert r.returncode == 1
    assert out["log_complete"] is False
    assert out["log_errors"] >= 1 and out["log_events"] == 0
    assert "/dev/full: write failed (No space left on device): the log is incomplete" in r.stderr


# ---- python -m sbms_tools.sil: bad options, models and values ----------------------------

@pytest.mark.parametrize("args, words", [
    (["--duration", "-1"], ["--duration", "-1 outside the range (0, 1e+06] s"]),
    (["--duration", "abc"], ["--duration", "'abc' is not a number"]),
    (["--duration", "nan"], ["--duration", "not a finite number"]),
    (["--goal", "1,2"], ["--goal", "2 values", "n = 6"]),
    (["--goal", "1,x,3"], ["--goal", "'x' is not a number"]),
    (["--model", "/nonexistent.json"], ["/nonexistent.json", "no such file"]),
    (["--model", "models/bad/zero_axis.json"], ["zero_axis.json", "links[0].axis", "zero"]),
    (["--plant-model", "models/twolink.json"], ["--plant-model", "n = 2"]),
    (["--wn", "1e200"], ["--wn", "outside the range (0, 10000] rad/s"]),
    (["--gains", "-1"], ["--gains", "outside the range [0, 1e+08]"]),
    (["--rate", "0"], ["--rate", "outside the range [1, 1e+06] Hz"]),
    (["--substeps", "1.5"], ["--substeps", "not an integer"]),
])
@pytest.mark.req("SBMS-IF-006", "SBMS-ERR-001")
def test_sil_bad_option_is_one_line_exit_2_before_anything_runs(args, words, tmp_path):
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = subprocess.run([sys.executable, "-m", "sbms_tools.sil", "--mode", "inproc", "--name", "bad",
                        "--runs-dir", str(tmp_path), *args], capture_output=True, text=True,
                       cwd=REPO_ROOT, timeout=60)
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    # the CPU time of the tool (and what it started), not the wall clock: nothing ran
    dt = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("sil: ")
    for w in words:
        assert w in lines[0]
    assert dt < 5.0
    assert not (tmp_path / "bad").exists()       # nothing was started or written


@pytest.mark.parametrize("args, words", [
    (["--kp", "-1"], ["--kp: '-1': value 1 outside the range [0, 1e+08] 1/s^2"]),
    (["--kv", "1e300", "--kp", "1"], ["--kv: '1e300': value 1 outside the range [0, 20000] 1/s"]),
    (["--wn", "1e200"], ["--wn: '1e200' outside the range (0, 10000] rad/s"]),
    (["--duration", "1e300"], ["--duration: '1e300' outside the range (0, 1e+06] s"]),
])
@pytest.mark.req("SBMS-IF-006", "SBMS-NODE-001")
def test_sbms_sil_gain_out_of_range_names_option_and_range(args, words):
    r = subprocess.run([BIN / "sbms-sil", "--model", TABLE1, *args], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [f"sbms-sil: {words[0]}"]


def case_logger_udp_loss(r, log, count, recv_buf):
    # the logger with a small socket buffer of its own, frozen during a burst: the kernel
    # drops what does not fit; one more state after it resumes makes the lost tail a gap
    head, query = r.url.split("?", 1)
    url = f"{head}?ttl=0&recv_buf_size={recv_buf}"
    p = r.start("logger", [BIN / "sbms-lcm-log", "--lcm-url", url, "--channel", r.prefix + ".*", log])
    p.p.send_signal(signal.SIGSTOP)
    for k in range(count):
        r.publish_state(k, 1000 * k, [0.0] * 6)
    time.sleep(0.05)
    p.p.send_signal(signal.SIGCONT)
    time.sleep(0.3)
    r.publish_state(count, 1000 * count, [0.0] * 6)
    time.sleep(0.1)
    rc, summ, err = _stop(p)
    return {"rc": rc, "summary": summ, "stderr": err, "logged": _count_events(log)}


@pytest.mark.req("SBMS-LOG-003")
def test_lcm_log_makes_kernel_udp_loss_visible(tmp_path):
    count = 2000
    res = rig.run_case(__file__, "case_logger_udp_loss", timeout_s=60, log=str(tmp_path / "u.lcmlog"),
                       count=count, recv_buf=65536)
    st = [v for k, v in res["summary"]["seq"].items() if k.endswith("SBMS_STATE")][0]
    # every state sent is either in the log or counted missing, and the loss is real
    assert res["logged"] == st["received"]
    assert st["received"] + st["missing"] == count + 1
    assert st["missing"] > 0 and st["last"] == count
    assert res["rc"] == 1 and res["summary"]["complete"] is False
    assert f"{st['missing']} messages missing" in res["stderr"]


# ---- model bounds: the reference loader agrees with the C loader -------------------------

OUT_OF_BOUNDS = [
    (("base",), "mass", 1e300, "base.mass", "1e+300 outside the range [1e-06, 1e+06] kg"),
    (("links", 1), "mass", 1.000001e6, "links[1].mass", "outside the range [1e-06, 1e+06] kg"),
    (("links", 0), "mass", 1e-300, "links[0].mass", "outside the range"),
    (("base",), "inertia", [[1e300, 0, 0], [0, 1e300, 0], [0, 0, 1e300]], "base.inertia",
     "element [0][0]: 1e+300 outside the range [-1e+12, 1e+12] kg m^2"),
    (("links", 1), "inertia", [[1, 0, 0], [0, 1, 0], [0, 0, 1e-7]], "links[1].inertia", "ratio"),
    (("links", 0), "inertia", [[1e-13, 0, 0], [0, 1e-13, 0], [0, 0, 1e-13]], "links[0].inertia",
     "outside the range [1e-12, 1e+12]"),
    (("base",), "b", [0, 0, 1e300], "base.b", "element 2: 1e+300 outside the range [-1000, 1000] m"),
    (("links", 1), "a", [-1000.001, 0, 0], "links[1].a", "element 0: -1000.001 outside the range"),
    (("links", 0), "axis", [0, 0, 1e300], "links[0].axis", "element 2: 1e+300 outside the range"),
    (("links", 0, "limits"), "q", [-1e300, 0], "links[0].limits.q", "element 0: -1e+300 outside the range"),
    (("links", 0, "limits"), "qd", 1e300, "links[0].limits.qd", "outside the range [1e-09, 1000] rad/s"),
    (("links", 0, "limits"), "tau", 1e300, "links[0].limits.tau", "outside the range [1e-09, 1e+09] N m"),
]


@pytest.mark.parametrize("where, key, value, path, words", OUT_OF_BOUNDS)
@pytest.mark.req("SBMS-MOD-009", "SBMS-MOD-003")
def test_model_bounds_reference_and_c_loader_agree(where, key, value, path, words, tmp_path):
    from sbms_tools.model import ModelError, validate
    src = two_links_with(where, key, value)
    f = tmp_path / "m.json"
    f.write_text(json.dumps(src))
    with pytest.raises(ModelError) as exc:
        validate(json.loads(f.read_text()))
    assert str(exc.value).startswith(path + ":") and words in str(exc.value)
    r = subprocess.run([BIN / "sbms-eval", "--model", f], input="", capture_output=True, text=True, timeout=10)
    assert r.returncode == 2
    assert f"{f}: {path}:" in r.stderr and words in r.stderr
