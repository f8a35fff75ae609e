"""A node-level test rig: the nodes as `make sil` starts them, driven over LCM by a script.

A scenario is a plain function `case(rig, **kwargs) -> dict` (JSON-serialisable result). It
runs inside a private network namespace of its own (`unshare --net`, loopback up,
multicast routed to it), so no packet leaves the host and parallel runs do not hear each
other:

    from sbms_tools import rig
    result = rig.run_case("tests_mod_path.py", "case_name", duration=1.0)

`run_case` re-executes this module inside the namespace (`python -m sbms_tools.rig FILE
FUNC JSON`), which imports FILE, builds a Rig and calls FUNC(rig, **kwargs); the result
comes back as the last line of stdout. Inside, the Rig gives:

  - url / prefix        a random multicast port (ttl=0) and a channel prefix for this run
  - start(name, argv)   a node (sil.Proc), waited for its "ready" line when asked
  - health(node)        the latest health message of a node ("controller", "plant", or the
    node's own name) as {"seq", "utime", "final", "counters": {name: value}}, so that a
    fault test asserts exact counter changes: h0 = rig.health("controller"); ...;
    rig.health("controller")["counters"]["states_undecodable"] - h0[...] == 3
  - states/commands/telemetry/goals   every message seen on the run's channels, decoded
    with the lcm-gen Python types, each as (receive time on CLOCK_MONOTONIC in s, msg)
  - publish_state / publish_goal / publish_command / publish_raw   messages as another
    process on the same host would send them
  - unsubscribe(name, ..)   stop hearing a channel

Nothing here is a mock: the nodes are the built programs, the transport is LCM over UDP.
"""

import importlib.util
import json
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

from sbms_tools import BIN_DIR, GEN_PY, REPO_ROOT, sil
MODEL = REPO_ROOT / "models" / "table1.json"
RIG_QUEUE = 200000

N_MAX = 12
"""Fixed array size of the LCM types."""


class CaseError(RuntimeError):
    """The scenario failed inside the namespace (its traceback is in the message)."""


def run_case(path, func, timeout_s=120.0, **kwargs):
    """Runs FUNC of the file PATH in a new network namespace; returns its result dict."""
    prefix = sil.unshare_prefix()
    cmd = prefix + [sys.executable, "-m", "sbms_tools.rig", str(path), func, json.dumps(kwargs)]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT / "tools"), str(GEN_PY)]
                                        + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env)
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    if r.returncode != 0 or not lines:
        raise CaseError(f"{func} failed (exit {r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return json.loads(lines[-1])


def goal_tag(key, goal):
    """HMAC-SHA-256(key, "sbms-goal-v1" || encode(goal with tag = 0)) (goal_auth.h)."""
    import hashlib
    import hmac
    saved = goal.tag
    goal.tag = bytes(32)
    data = goal.encode()
    goal.tag = saved
    return hmac.new(bytes(key), b"sbms-goal-v1" + data, hashlib.sha256).digest()


def mono_s():
    """CLOCK_MONOTONIC in seconds (the nodes' clock)."""
    return time.clock_gettime(time.CLOCK_MONOTONIC)


def _pad(values, fill=0.0):
    v = [float(x) for x in values]
    return v + [fill] * (N_MAX - len(v))


class Rig:
    """The namespace's LCM, the run's channels, the nodes started, every message seen."""

    def __init__(self):
        import lcm
        from sbms import command_t, goal_t, health_t, state_t, telemetry_t
        self.types = {"SBMS_STATE": state_t, "SBMS_COMMAND": command_t,
                      "SBMS_GOAL": goal_t, "SBMS_TELEMETRY": telemetry_t, "SBMS_HEALTH": health_t}
        self.state_t, self.command_t, self.goal_t = state_t, command_t, goal_t
        port = random.randint(20000, 32000)   # below the ephemeral ports (see sil.py)
        self.url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"
        self.prefix = f"R{port}_"
        self.lc = lcm.LCM(self.url)
        self.messages = {k: [] for k in self.types}
        self.undecodable = {k: 0 for k in self.types}
        self.procs = []
        self._lock = threading.Lock()
        self._subs = {name: self.lc.subscribe(self.prefix + name, self._handler(name))
                      for name in self.types}
        for sub in self._subs.values():
            # LCM keeps 30 unhandled messages per subscription by default and drops the rest:
            # a loaded host that keeps this process from its handler for 30 ms would make
            # the rig lose what the nodes sent (RIG_QUEUE: minutes of 1 kHz traffic)
            sub.set_queue_capacity(RIG_QUEUE)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    # ---- receiving ------------------------------------------------------------------

    def _handler(self, name):
        def handle(channel, data):
            t = mono_s()
            try:
                msg = self.types[name].decode(data)
            except (ValueError, Exception):  # noqa: BLE001 - counted, a test may send junk
                self.undecodable[name] += 1
                return
            with self._lock:
                self.messages[name].append((t, msg))
        return handle

    def unsubscribe(self, *names):
        """Stops hearing channels (e.g. the flooded ones of tools/tests/test_flood.py, whose
        Python decoding would compete with the nodes for the CPU)."""
        for name in names:
            sub = self._subs.pop(name, None)
            if sub is not None:
                self.lc.unsubscribe(sub)

    def _spin(self):
        while not self._stop.is_set():
            self.lc.handle_timeout(20)

    def seen(self, name):
        """A copy of the (t, msg) list of a channel."""
        with self._lock:
            return list(self.messages[name])

    @property
    def commands(self):
        return self.seen("SBMS_COMMAND")

    @property
    def telemetry(self):
        return self.seen("SBMS_TELEMETRY")

    @property
    def states(self):
        return self.seen("SBMS_STATE")

    NODE_NAMES = {"controller": "sbms-controller", "plant": "sbms-plant"}

    def health(self, node, wait_s=0.0, after_seq=None):
        """The latest health message of a node as a dict (None if none arrived).

        node: "controller", "plant" or the node's own name. wait_s: wait up to this long for
        one (with after_seq: for one with a seq above it, e.g. the next periodic one)."""
        from sbms_tools.lcmlog import health_dict
        name = self.NODE_NAMES.get(node, node)

        def latest():
            for _, m in reversed(self.seen("SBMS_HEALTH")):
                if m.node == name:
                    return m
            return None

        t_end = mono_s() + wait_s
        m = latest()
        while (m is None or (after_seq is not None and m.seq <= after_seq)) and mono_s() < t_end:
            time.sleep(0.005)
            m = latest()
        if m is None or (after_seq is not None and m.seq <= after_seq):
            return None
        return health_dict(m)

    def wait_for(self, name, pred, timeout_s):
        """Waits until some message of the channel satisfies pred; returns (t, msg) or None."""
        t_end = mono_s() + timeout_s
        k = 0
        while mono_s() < t_end:
            msgs = self.seen(name)
            for item in msgs[k:]:
                if pred(item[1]):
                    return item
            k = len(msgs)
            time.sleep(0.002)
        return None

    # ---- publishing -----------------------------------------------------------------

    def make_state(self, seq, utime, q, qd=None, twist=(0.0,) * 6, flags=0):
        m = self.state_t()
        m.utime, m.seq, m.n = int(utime), int(seq), len(q)
        m.q = _pad(q)
        m.qd = _pad(qd if qd is not None else [0.0] * len(q))
        m.p_I_b = [0.0, 0.0, 0.0]
        m.quat_I_b = [1.0, 0.0, 0.0, 0.0]
        m.v_b = [float(x) for x in twist[:3]]
        m.w_b = [float(x) for x in twist[3:]]
        m.momentum_I = [0.0] * 6
        m.flags = int(flags)
        return m

    def publish_state(self, seq, utime, q, qd=None, **kw):
        self.lc.publish(self.prefix + "SBMS_STATE", self.make_state(seq, utime, q, qd, **kw).encode())

    def make_goal(self, q_goal, duration_s, seq=1, utime=None, key=None, sender=1, counter=None):
        """A goal stamped with the wall clock (LCM's utime convention) unless utime is given;
        signed with key (32 bytes) as firmware/app/goal_auth.h specifies, computed here
        independently with the standard library's HMAC-SHA-256."""
        m = self.goal_t()
        if utime is None:
            utime = int(time.time() * 1e6)
        m.utime, m.seq, m.n = int(utime), int(seq), len(q_goal)
        m.q_goal = _pad(q_goal)
        m.duration_s = float(duration_s)
        m.sender_id, m.counter, m.tag = 0, 0, bytes(32)
        if key is not None:
            m.sender_id = int(sender)
            m.counter = int(counter if counter is not None else seq)
            m.tag = goal_tag(key, m)
        return m

    def publish_goal(self, q_goal, duration_s, seq=1, utime=None, **sign):
        self.lc.publish(self.prefix + "SBMS_GOAL", self.make_goal(q_goal, duration_s, seq, utime, **sign).encode())

    def publish_command(self, tau, seq, state_seq, utime=0, mode=1):
        m = self.command_t()
        m.utime, m.seq, m.state_seq, m.state_utime = int(utime), int(seq), int(state_seq), 0
        m.n = len(tau)
        m.tau = _pad(tau)
        m.mode, m.faults, m.saturated = int(mode), 0, 0
        self.lc.publish(self.prefix + "SBMS_COMMAND", m.encode())

    def publish_raw(self, name, data):
        self.lc.publish(self.prefix + name, bytes(data))

    # ---- nodes ----------------------------------------------------------------------

    def start(self, name, argv, wait_ready=True, timeout_s=10.0, env=None):
        """Starts a node; with wait_ready, waits for its "ready" line on stderr. env: extra
        environment variables (e.g. LD_PRELOAD of tests/shim/lcm_fail.c), over the rig's."""
        p = sil.Proc(name, argv, env=None if env is None else {**os.environ, **env})
        self.procs.append(p)
        if wait_ready and not p.ready.wait(timeout_s):
            raise RuntimeError(f"{name} not ready: {' | '.join(p.stderr[-5:])}")
        return p

    def controller(self, *extra, mode="realtime", model=MODEL, wait_ready=True, binary="sbms-controller",
                   env=None):
        argv = [BIN_DIR / binary, "--model", model, "--lcm-url", self.url, "--prefix", self.prefix,
                "--mode", mode, *extra]
        return self.start("controller", argv, wait_ready=wait_ready, env=env)

    def plant(self, *extra, mode="realtime", model=MODEL, wait_ready=False, env=None):
        argv = [BIN_DIR / "sbms-plant", "--model", model, "--lcm-url", self.url, "--prefix", self.prefix,
                "--mode", mode, *extra]
        return self.start("plant", argv, wait_ready=wait_ready, env=env)

    def close(self):
        for p in self.procs:
            p.stop()
        self._stop.set()
        self._thread.join(timeout=1.0)
        return {p.name: p.report() for p in self.procs}


def stream_states(rig, q, count, period_s=1e-3, seq0=0, utime0=0, qd=None, stop=None, pub_times=None):
    """Publishes count states at a fixed rate on absolute deadlines (as a 1 kHz plant does,
    utime advancing with the wall clock); returns the monotonic time of the last one. With
    pub_times (a list), appends the monotonic time (s) just before each state is sent: no
    receiver can have heard state k before pub_times[k]."""
    t0 = mono_s()
    t_last = t0
    for k in range(count):
        if stop is not None and stop():
            break
        deadline = t0 + k * period_s
        while True:
            now = mono_s()
            if now >= deadline:
                break
            if deadline - now > 5e-4:
                time.sleep(deadline - now - 4e-4)
        if pub_times is not None:
            pub_times.append(mono_s())
        rig.publish_state(seq0 + k, utime0 + int(round(k * period_s * 1e6)), q, qd)
        t_last = mono_s()
    return t_last


def _main(argv):
    path, func, kwargs = argv[0], argv[1], json.loads(argv[2])
    sil.setup_loopback()
    # the case's own folder first, as pytest has it (tools/tests/helpers.py and the like)
    sys.path.insert(0, os.path.dirname(os.path.abspath(path)))
    spec = importlib.util.spec_from_file_location("rig_case_module", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = Rig()
    try:
        result = getattr(mod, func)(r, **kwargs)
    finally:
        reports = r.close()
    if isinstance(result, dict):
        result.setdefault("processes", reports)
    print(json.dumps(result, default=float))
    sys.stdout.flush()


if __name__ == "__main__":
    _main(sys.argv[1:])
