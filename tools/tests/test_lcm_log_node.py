"""sbms-lcm-log, the program: its command line (each bad one a usage line or a named
value, status 2; an unwritable file status 1), LCM's default URL, and its per-channel
seq table at its bounds over UDP in a private namespace: 64 channels tracked and the rest
counted as untracked, a jump from a negative seq counted once, messages that are not
sbms types (or too short to carry a seq) logged but not tracked, channel names escaped in
the JSON summary."""

import os
import signal
import subprocess
import time

import pytest

from sbms_tools import rig

LOG = rig.BIN_DIR / "sbms-lcm-log"
USAGE = "usage: sbms-lcm-log [--lcm-url URL]"

pytestmark = pytest.mark.skipif(not LOG.exists(), reason="not built")


@pytest.mark.parametrize("args, line", [
    ([], USAGE),
    (["a.lcmlog", "b.lcmlog"], USAGE),
    (["--bogus", "a.lcmlog"], USAGE),
    (["--queue", "0", "a.lcmlog"], "sbms-lcm-log: bad --queue '0'"),
    (["--queue", "12x", "a.lcmlog"], "sbms-lcm-log: bad --queue '12x'"),
])
@pytest.mark.req("SBMS-NODE-001", "SBMS-ERR-001")
def test_bad_command_line_is_one_line_and_status_2(args, line, tmp_path):
    r = subprocess.run([str(LOG), *args], capture_output=True, text=True, timeout=10, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.splitlines()[0].startswith(line) and len(r.stderr.splitlines()) == 1, r.stderr
    assert not (tmp_path / "a.lcmlog").exists()


@pytest.mark.req("SBMS-LOG-001", "SBMS-ERR-001")
def test_unwritable_file_is_status_1_naming_it():
    r = subprocess.run([str(LOG), "--lcm-url", "memq://", "/nonexistent/dir/x.lcmlog"],
                       capture_output=True, text=True, timeout=10)
    assert r.returncode == 1
    assert r.stderr.strip() == "sbms-lcm-log: cannot write /nonexistent/dir/x.lcmlog: No such file or directory"


@pytest.mark.req("SBMS-LOG-002", "SBMS-NODE-002")
def test_default_url_from_the_environment_and_a_clean_stop(tmp_path):
    # no --lcm-url: LCM's default, here memq:// from LCM_DEFAULT_URL (nothing leaves the
    # process); SIGTERM with nothing in flight: an empty, complete log and exit 0
    env = dict(os.environ, LCM_DEFAULT_URL="memq://")
    path = tmp_path / "x.lcmlog"
    p = subprocess.Popen([str(LOG), "--allow-network", path], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)
    time.sleep(0.3)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=15)
    assert p.returncode == 0, err
    assert '"events":0' in out and '"complete":true' in out
    assert path.exists() and path.stat().st_size == 0


def case_many_channels(r, log, channels=66):
    p = r.start("logger", [LOG, "--lcm-url", r.url, "--channel", r.prefix + ".*", "--queue", "5000", log])
    for c in range(channels):                                  # one state on each: 64 tracked
        r.lc.publish(f"{r.prefix}CH{c:02d}", r.make_state(0, 0, [0.0] * 6).encode())
    neg = r.prefix + 'Q"\\\x01'                               # a quote, a backslash, a control byte
    r.lc.publish(neg, r.make_state(-5, 0, [0.0] * 6).encode())   # not tracked: the table is full
    r.publish_raw("SHORT", b"\x00" * 10)                      # shorter than fingerprint + utime + seq
    r.publish_raw("OTHER", b"\x01" * 40)                      # not an sbms type
    time.sleep(0.5)
    p.p.send_signal(signal.SIGTERM)
    code = p.wait(15.0)
    rep = p.report()
    return {"exit": code, "summary": rep["summary"], "stderr": rep["stderr_tail"], "prefix": r.prefix}


def case_negative_seq(r, log):
    p = r.start("logger", [LOG, "--lcm-url", r.url, "--channel", r.prefix + ".*", log])
    ch = r.prefix + 'N"\\\x01'
    for seq in (-5, 2, 3, 1):               # -5 -> 2: one jump from a negative seq; 1: reordered
        r.lc.publish(ch, r.make_state(seq, 0, [0.0] * 6).encode())
        time.sleep(0.01)
    time.sleep(0.3)
    p.p.send_signal(signal.SIGTERM)
    code = p.wait(15.0)
    rep = p.report()
    return {"exit": code, "summary": rep["summary"], "stdout": p.stdout, "prefix": r.prefix}


@pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")
@pytest.mark.req("SBMS-LOG-003")
def test_seq_table_holds_64_channels_and_counts_the_rest(tmp_path):
    res = rig.run_case(__file__, "case_many_channels", log=str(tmp_path / "x.lcmlog"))
    s = res["summary"]
    assert s is not None, res["stderr"]
    assert s["received"] == s["events"] == 69 and s["write_errors"] == 0
    assert len(s["seq"]) == 64 and s["untracked_channels"] == 3     # CH64, CH65 and the quoted one
    assert all(v["received"] == 1 and v["type"] == "state_t" for v in s["seq"].values())
    assert s["seq_missing"] == 0 and res["exit"] == 0


@pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")
@pytest.mark.req("SBMS-LOG-003")
def test_a_jump_from_a_negative_seq_is_one_gap_and_names_are_escaped(tmp_path):
    res = rig.run_case(__file__, "case_negative_seq", log=str(tmp_path / "x.lcmlog"))
    s = res["summary"]
    ch = res["prefix"] + 'N"\\\x01'
    # the summary line is JSON: the quote, the backslash and the control byte are escaped
    assert any(('N\\"\\\\\\u0001"' in line) for line in res["stdout"]), res["stdout"]
    t = s["seq"][ch]
    assert (t["first"], t["last"], t["received"], t["missing"], t["reordered"]) == (-5, 3, 4, 1, 1)
    assert s["seq_missing"] == 1 and s["complete"] is False and res["exit"] == 1
