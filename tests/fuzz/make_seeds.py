#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets into tests/fuzz/corpus/<target>/.

    PYTHONPATH=tools:build/host/gen/py python3 tests/fuzz/make_seeds.py runs/NAME/NAME.lcmlog

Sources: the state, goal and command messages of a real SIL run (the LCM log of
`make sil`), the models in models/ (good and bad), and sbms-eval input lines like those of
tests/test_sbms_eval.c. The operation encodings are those of the targets' file comments
(tests/fuzz/fuzz_<target>.c). Run from the repository root; it replaces the seed files it
writes (seed_*) and leaves other files alone.
"""
import glob
import os
import struct
import sys

import lcm

OUT = "tests/fuzz/corpus"


def write(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "seed_" + name), "wb") as f:
        f.write(data)


def log_messages(path):
    """The raw message bytes of a log, by channel suffix (STATE, GOAL, COMMAND)."""
    out = {"STATE": [], "GOAL": [], "COMMAND": []}
    for ev in lcm.EventLog(path, "r"):
        for k in out:
            if ev.channel.endswith("SBMS_" + k):
                out[k].append(bytes(ev.data))
    return out


def raw(op, data):
    """A raw-message operation: opcode, u16 length, the bytes."""
    return bytes([op]) + struct.pack("<H", len(data)) + data


def restamp_goal(data):
    """The goal with its utime on the target's wall clock (WALL0_US + 2 ms), so that it is
    not stale there. Without a goal in the log (make sil gives the controller its goal by
    option), the goal of make sil: SIL_GOAL in SIL_TRAJ_DURATION = 10 s, seq 1."""
    from sbms import goal_t
    if data:
        g = goal_t.decode(data)
    else:
        g = goal_t()
        g.seq, g.n, g.duration_s = 1, 6, 10.0
        g.q_goal = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4] + [0.0] * 6
    g.utime = 1700000000000000 + 2000
    return g.encode()


def controller_seeds(msgs):
    states, goals = msgs["STATE"], msgs["GOAL"]
    goal = restamp_goal(goals[0] if goals else None)
    # lockstep: the run's first states, the goal after the first, one cycle per state
    for cfg in (1, 0, 3):
        seq = bytes([cfg])
        for i, s in enumerate(states[:40]):
            seq += raw(0, s)
            if i == 1 and goal:
                seq += raw(1, goal)
            seq += bytes([2]) + struct.pack("<H", 1000)
        write("controller", "sil_cfg%d" % cfg, seq)
    # structured: states answered at once, a goal, a long motion
    body = bytes([5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]) * 3
    body += bytes([4]) + bytes([10, 5, 251, 20, 0, 3]) + bytes([40, 0])
    body += bytes([5, 0] + [1, 0] * 6) * 60
    write("controller", "structured_lockstep", bytes([1]) + body)
    write("controller", "structured_realtime", bytes([0]) + body)
    # faults after a goal: a restarted plant (then 15 states of the new stream: a
    # resync), a time warp, a seq jump, a NaN, a wrong n, a base twist; each with the
    # operands of fuzz_controller.c's next_state
    operands = {1: [], 2: [0x40, 0], 3: [0x10, 0], 4: [3, 1], 5: [7], 6: [1, 20]}
    for how in range(1, 7):
        seq = bytes([1]) + bytes([5, 0] + [0] * 12) * 5
        seq += bytes([4]) + bytes([10, 5, 251, 20, 0, 3]) + bytes([200, 0])
        seq += bytes([5, 0] + [0] * 12) * 5
        seq += bytes([5 | (how << 3), 0] + [0] * 12 + operands[how])
        seq += bytes([5, 0] + [0] * 12) * 15
        write("controller", "fault%d" % how, seq)


def plant_seeds(msgs):
    cmds = msgs["COMMAND"]
    for cfg in (0, 1):
        seq = bytes([cfg])
        for c in cmds[:60]:
            seq += raw(0 | 4 | 8, c)
        write("plant_node", "sil_cfg%d" % cfg, seq)
    # structured commands: in range, beyond the limits, NaN, wrong n; realtime clock steps
    for cfg in (0, 1, 2, 5):
        seq = bytes([cfg])
        for k in range(25):
            seq += bytes([1]) + struct.pack("<12h", *([(k * 97) % 4000 - 2000] * 12))
            seq += bytes([3]) + struct.pack("<H", 1)
        seq += bytes([1 | 0x80 | 0x40]) + bytes(24) + bytes([2])
        seq += bytes([1 | 0x10]) + bytes(24) + bytes([1 | 0x20]) + bytes(24)
        write("plant_node", "structured_cfg%d" % cfg, seq)


def model_seeds():
    for p in sorted(glob.glob("models/*.json") + glob.glob("models/bad/*.json")):
        with open(p, "rb") as f:
            data = f.read()
        name = os.path.relpath(p, "models").replace("/", "_")
        write("model_json", name, data)


def eval_seeds():
    lines = [
        '{"q":[0,0,0,0,0,0]}',
        '{"q":[0.1,-0.2,0.3,-0.4,0.5,-0.6], "qd":[0.1,0.2,0.3,0.4,0.5,0.6]}',
        '{"base_twist":[0.01,0.02,0.03,0.1,0.2,0.3], "q":[1,1,1,1,1,1],"qd":[1,0,0,0,0,1]}',
        '{"q":[0,0,0',
        '{"qd":[0,0,0,0,0,0]}',
        '{"q":[0,0,0,0,0]}',
        '{"q":{"a":1}}',
        '{"q":[0,0,0,0,0,"0"]}',
        '{"q":[0,0,0,0,0,0],"qd":[0,0,1e999,0,0,0]}',
        '{"q":[0,0,0,0,0,0],"base_twist":[0,0,0]}',
        '{"q":[0,0,0,0,0,0],"qdot":[0,0,0,0,0,0]}',
        '{"q":[0,0,0,0,0,0],"q":[1,1,1,1,1,1]}',
        '{"q":[0,0,0,0,0,0]} trailing',
        '{"q":[1e308,0,0,0,0,0],"qd":[1e308,1e308,1e308,1e308,1e308,1e308]}',
        '{"q":[3.1,-3.1,3.1,-3.1,3.1,-3.1],"qd":[-1,-1,-1,-1,-1,-1]}',
        '{"q":[0,0,0,0,0,0],"a\\"b\\\\c\\u0001":1}',
        '',
        '[]',
        '{"q":[0.1,0.2,0.3,0.4,0.5,0.6],"qd":[1,0,0,0,0,0],"base_pose":[1,2,3,0.9,0.1,0.2,0.3]}',
        '{"q":[0,0,0,0,0,0],"base_pose":[0,0,0,0,0,0,0]}',
    ]
    for i, line in enumerate(lines):
        write("eval_line", "line%02d" % i, line.encode())


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: make_seeds.py RUN.lcmlog")
    msgs = log_messages(sys.argv[1])
    if not msgs["STATE"] or not msgs["COMMAND"]:
        sys.exit("make_seeds.py: %s has no states or no commands" % sys.argv[1])
    controller_seeds(msgs)
    plant_seeds(msgs)
    model_seeds()
    eval_seeds()
    for t in sorted(os.listdir(OUT)):
        files = os.listdir(os.path.join(OUT, t))
        print("%s: %d seeds" % (t, len(files)))


if __name__ == "__main__":
    main()
