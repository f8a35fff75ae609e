"""sbms-goal's counter file: concurrent senders, crash safety, bounds, corrupt files.

- 600 sbms-goal processes started at once with one --state (over UDP in a private
  namespace): every one succeeds, the 600 counters printed are distinct, the state file
  ends with the largest, and the goals arrive in counter order (the flock on <state>.lock
  is held until the goal is sent).
  Before: they shared <state>.tmp: 279 of 600 failed, some counters were issued twice.
- The write is crash-safe: under strace, the new counter is written to a temporary file
  of the same folder, that file fsynced, renamed over the state file, then the folder
  fsynced, all under the lock.  Before: no fsync of the folder.
- A counter at or beyond SBMS_GOAL_AUTH_COUNTER_MAX (9e15; INT64_MAX included) is
  refused with a clear error, and so is a file that is not one decimal number, or that
  cannot be read: exit 1, the state file byte for byte as it was.
  Before: INT64_MAX read from the file gave INT64_MAX + 1 (undefined; a negative counter
  was sent), a number followed by junk was taken.
"""

import json
import os
import re
import subprocess
import time

import pytest

from sbms_tools import rig

CLI = rig.BIN_DIR / "sbms-goal"
pytestmark = pytest.mark.skipif(not CLI.exists(), reason="not built")
GOAL = "0.05,0.04,0.03,0.02,0.01,0.0"
COUNTER_MAX = 9_000_000_000_000_000
NSEND = 600


def write_key(path):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.write(fd, os.urandom(32))
    os.close(fd)


def case_concurrent(r, keyfile, statefile, nsend):
    write_key(keyfile)
    argv = [str(CLI), "--goal", GOAL, "--key", keyfile, "--sender", "3", "--state", statefile,
            "--lcm-url", r.url, "--prefix", r.prefix]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(nsend)]
    outs = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    time.sleep(0.5)                                    # the last datagrams to the rig's thread
    with open(statefile) as f:
        final = f.read()
    return {"rc": [o[2] for o in outs], "stdout": [o[0].strip() for o in outs],
            "stderr": [o[1].strip() for o in outs if o[1].strip()][:5], "final": final,
            "arrived": [m.counter for t, m in r.seen("SBMS_GOAL")],
            "leftovers": sorted(os.listdir(os.path.dirname(statefile)))}


@pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")
@pytest.mark.req("SBMS-GOAL-007")
def test_concurrent_senders_of_one_state_file_get_distinct_increasing_counters(tmp_path):
    state = tmp_path / "st" / "goal-3.counter"
    res = rig.run_case(__file__, "case_concurrent", timeout_s=600.0, keyfile=str(tmp_path / "key"),
                       statefile=str(state), nsend=NSEND)
    failures = sum(1 for rc in res["rc"] if rc != 0)
    counters = [json.loads(line)["counter"] for line in res["stdout"] if line]
    print(f"{NSEND} concurrent sends: {failures} failed, {len(set(counters))} distinct counters,"
          f" {len(res['arrived'])} heard")
    assert failures == 0, res["stderr"]
    assert len(counters) == NSEND and len(set(counters)) == NSEND, "a counter was issued twice"
    assert res["final"] == f"{max(counters)}\n"
    # issued and sent under the lock: the goals heard arrive in counter order (a datagram
    # the rig did not hear is allowed for; none heard twice, none not issued)
    arrived = res["arrived"]
    assert arrived == sorted(set(arrived)) and set(arrived) <= set(counters)
    assert len(arrived) > 0
    # no temporary file left behind: the state file and its lock file
    assert res["leftovers"] == ["goal-3.counter", "goal-3.counter.lock"], res["leftovers"]


@pytest.mark.req("SBMS-GOAL-007")
def test_the_counter_is_written_crash_safe_under_the_lock(tmp_path):
    key, state, trace = tmp_path / "key", tmp_path / "goal.counter", tmp_path / "trace"
    write_key(key)
    state.write_text("1000\n")
    r = subprocess.run(["strace", "-f", "-o", str(trace), "-e", "trace=openat,flock,fsync,fdatasync,rename,renameat,"
                        "renameat2,close,read,write", str(CLI), "--goal", GOAL, "--key", str(key), "--state",
                        str(state), "--lcm-url", "memq://"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    counter = json.loads(r.stdout)["counter"]
    assert state.read_text() == f"{counter}\n" and counter > 1000
    lines = trace.read_text().splitlines()
    fds = {}                                  # fd -> path, from the openat lines

    def find(pred, start=0):
        for k in range(start, len(lines)):
            if pred(lines[k]):
                return k
        raise AssertionError(f"not in the trace after line {start}: {pred.__doc__}\n" + "\n".join(lines))

    for ln in lines:
        m = re.search(r'openat\(AT_FDCWD, "([^"]+)",.*\)\s+= (\d+)', ln)
        if m:
            fds.setdefault(m.group(2), []).append(m.group(1))
    lock = find(lambda ln: re.search(r"flock\(\d+, LOCK_EX\)\s+= 0", ln))
    read_state = find(lambda ln: f'openat(AT_FDCWD, "{state}", O_RDONLY' in ln)
    m = re.search(r'rename(?:at2?)?\((?:AT_FDCWD, )?"([^"]+)", (?:AT_FDCWD, )?"' + re.escape(str(state)) + '"',
                  "\n".join(lines))
    assert m, "no rename over the state file"
    tmp = m.group(1)
    assert os.path.dirname(tmp) == str(tmp_path) and tmp != str(state) + ".tmp"
    tmp_open = find(lambda ln: f'openat(AT_FDCWD, "{tmp}"' in ln)
    tmp_fd = re.search(r"= (\d+)$", lines[tmp_open]).group(1)
    fsync_tmp = find(lambda ln: re.match(rf"\d+\s+f(data)?sync\({tmp_fd}\)\s+= 0", ln), tmp_open)
    rename = find(lambda ln: "rename" in ln and tmp in ln, fsync_tmp)
    dir_open = find(lambda ln: f'openat(AT_FDCWD, "{tmp_path}", O_RDONLY' in ln and "O_DIRECTORY" in ln, rename)
    dir_fd = re.search(r"= (\d+)$", lines[dir_open]).group(1)
    fsync_dir = find(lambda ln: re.match(rf"\d+\s+f(data)?sync\({dir_fd}\)\s+= 0", ln), dir_open)
    assert lock < read_state < tmp_open < fsync_tmp < rename < dir_open < fsync_dir
    assert str(state) + ".lock" in fds[re.search(r"flock\((\d+),", lines[lock]).group(1)]


def run_cli(tmp_path, state, *extra):
    key = tmp_path / "key"
    if not key.exists():
        write_key(key)
    return subprocess.run([str(CLI), "--goal", GOAL, "--key", str(key), "--state", str(state), "--lcm-url", "memq://",
                           *extra], capture_output=True, text=True, timeout=30)


@pytest.mark.req("SBMS-GOAL-008", "SBMS-ERR-001")
@pytest.mark.parametrize("content, word", [
    (b"9223372036854775807\n", "largest"),          # INT64_MAX
    (b"9000000000000000\n", "largest"),             # the bound itself: nothing can follow it
    (b"99999999999999999999\n", "not a counter"),   # beyond int64
    (b"12abc\n", "not a counter"),
    (b"12\n13\n", "not a counter"),
    (b"-5\n", "not a counter"),
    (b" 12\n", "not a counter"),
    (b"", "not a counter"),
    (b"\xff\xfe\n", "not a counter"),
])
def test_a_counter_at_the_bound_or_a_corrupt_file_is_refused_and_left_as_is(tmp_path, content, word):
    state = tmp_path / "goal.counter"
    state.write_bytes(content)
    before = os.stat(state)
    r = run_cli(tmp_path, state)
    assert r.returncode == 1 and r.stdout == "", (r.returncode, r.stdout, r.stderr)
    assert word in r.stderr and str(state) in r.stderr and "left as it is" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert state.read_bytes() == content and os.stat(state).st_mtime_ns == before.st_mtime_ns
    assert sorted(os.listdir(tmp_path)) == ["goal.counter", "goal.counter.lock", "key"]


@pytest.mark.req("SBMS-GOAL-008", "SBMS-ERR-001")
def test_an_unreadable_state_file_is_refused(tmp_path):
    state = tmp_path / "goal.counter"
    state.mkdir()                                     # opens, but does not read (EISDIR), even for root
    r = run_cli(tmp_path, state)
    assert r.returncode == 1 and "Is a directory" in r.stderr and "left as it is" in r.stderr, r.stderr
    assert state.is_dir() and os.listdir(state) == []


@pytest.mark.req("SBMS-GOAL-008")
def test_the_last_counter_below_the_bound_gives_the_bound_then_none(tmp_path):
    state = tmp_path / "goal.counter"
    state.write_text(f"{COUNTER_MAX - 1}")            # without a newline: still one number
    r = run_cli(tmp_path, state)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["counter"] == COUNTER_MAX and state.read_text() == f"{COUNTER_MAX}\n"
    r = run_cli(tmp_path, state)
    assert r.returncode == 1 and "largest" in r.stderr and state.read_text() == f"{COUNTER_MAX}\n"
    # a fresh file starts from the wall clock (us)
    fresh = tmp_path / "sub" / "fresh.counter"
    t0 = int(time.time() * 1e6)
    r = run_cli(tmp_path, fresh)
    # load-free: the counter's value is the wall clock by contract, a lower bound a loaded host only raises
    assert r.returncode == 0 and json.loads(r.stdout)["counter"] >= t0, r.stderr
