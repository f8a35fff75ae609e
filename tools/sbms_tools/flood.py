"""A flood of malformed LCM packets, written straight to the multicast group over a UDP socket.

    python -m sbms_tools.flood --url URL --prefix P --channels SBMS_STATE,SBMS_GOAL,SBMS_COMMAND
                               --count N --rate R [--seed S]

sends N packets to each channel, round robin over the channels, R packets a second in all
(paced on CLOCK_MONOTONIC in batches), then prints one JSON line: the packets sent per
channel and kind, the wall time and the achieved rate. Only inside a private network
namespace (tools/sbms_tools/rig.py, sil.py): the URL must be a udpm URL with ttl=0.

The LCM UDP wire format (lcm/lcm_udpm.c, "short" messages, one datagram each): a 4-byte
magic "LC02" (0x4c433032, big endian), a 4-byte sequence number, the channel name and a
NUL, then the payload. A datagram whose magic is neither LC02 nor LC03 (fragments) is
dropped by LCM's receive thread before any subscriber sees it.

The kinds, each a fixed share of a channel's packets (KINDS: name, weight, fate):
  random       random bytes, 0-400 of them                     undecodable (fingerprint)
  truncated    a valid message of the channel's type cut short  undecodable (too short)
  fingerprint  a valid message with a fingerprint byte flipped  undecodable
  wrong_type   a valid message of another sbms type             undecodable (fingerprint)
  oversize_n   the channel's type with n = +-2^31-1 or 13..1e9  decodes (fixed arrays)
  nonfinite    the channel's type with NaN and +-Inf fields     decodes
  bad_magic    a valid message behind a wrong magic             not delivered by LCM
The two that decode are made so that no node may act on them: a state's seq is a random
number in [2^40, 2^62] (a seq jump for the controller's stream check, never a candidate
stream: no two are within 1000), a command's state_seq too (a state the plant never
published), a goal is unsigned or carries a random tag (refused by --key).
"""

import argparse
import json
import math
import random
import socket
import struct
import sys
import time
from urllib.parse import parse_qs, urlparse

MAGIC_SHORT = 0x4C433032
KINDS = [("random", 3, "undecodable"), ("truncated", 3, "undecodable"),
         ("fingerprint", 2, "undecodable"), ("wrong_type", 2, "undecodable"),
         ("oversize_n", 2, "decoded"), ("nonfinite", 2, "decoded"), ("bad_magic", 1, "dropped")]
FATE = {k: f for k, _, f in KINDS}
N_MAX = 12
POOL = 256          # distinct packets made per (channel, kind); sent in turn
SEQ_LO, SEQ_HI = 1 << 40, 1 << 62


def parse_url(url):
    """(group, port) of a udpm URL with ttl=0; ValueError otherwise."""
    u = urlparse(url)
    if u.scheme != "udpm" or u.hostname is None or u.port is None:
        raise ValueError(f"--url: {url!r} is not udpm://GROUP:PORT")
    ttl = parse_qs(u.query).get("ttl", ["0"])[0]
    if ttl != "0":
        raise ValueError(f"--url: ttl={ttl}: the flood stays on this host (ttl=0 only)")
    return u.hostname, u.port


def _types():
    from sbms import command_t, goal_t, state_t
    return {"SBMS_STATE": state_t, "SBMS_GOAL": goal_t, "SBMS_COMMAND": command_t}


def _bad_float(rng):
    return rng.choice([math.nan, math.inf, -math.inf])


def _message(cls, rng, kind):
    """A well-formed message of cls for the decoding kinds (and the base of the others)."""
    m = cls()
    name = cls.__name__
    n = 6
    if kind == "oversize_n":
        n = rng.choice([2 ** 31 - 1, -2 ** 31, 13, rng.randint(13, 10 ** 9), -1])
    m.n = n
    bad = kind == "nonfinite"
    if name == "state_t":
        m.utime, m.seq = rng.randint(0, SEQ_HI), rng.randint(SEQ_LO, SEQ_HI)
        m.q = [rng.uniform(-3, 3) for _ in range(N_MAX)]
        m.qd = [rng.uniform(-1, 1) for _ in range(N_MAX)]
        m.p_I_b, m.quat_I_b = [0.0] * 3, [1.0, 0.0, 0.0, 0.0]
        m.v_b, m.w_b, m.momentum_I = [0.0] * 3, [0.0] * 3, [0.0] * 6
        m.energy_J = m.work_J = 0.0
        m.flags = rng.randint(0, 2 ** 31 - 1)
        if bad:
            for _ in range(rng.randint(1, 4)):
                getattr(m, rng.choice(["q", "qd", "w_b", "v_b", "quat_I_b"]))[0] = _bad_float(rng)
    elif name == "goal_t":
        m.utime, m.seq = int(time.time() * 1e6), rng.randint(1, SEQ_HI)
        m.q_goal = [rng.uniform(-1, 1) for _ in range(N_MAX)]
        m.duration_s = rng.uniform(0.5, 5.0)
        m.sender_id, m.counter = rng.randint(0, 100), rng.randint(0, SEQ_HI)
        m.tag = bytes(32) if rng.random() < 0.5 else bytes(rng.getrandbits(8) for _ in range(32))
        if bad:
            m.q_goal[rng.randrange(6)] = _bad_float(rng)
            if rng.random() < 0.5:
                m.duration_s = _bad_float(rng)
    else:  # command_t
        m.utime, m.seq = rng.randint(0, SEQ_HI), rng.randint(0, SEQ_HI)
        m.state_seq, m.state_utime = rng.randint(SEQ_LO, SEQ_HI), 0
        m.tau = [rng.uniform(-20, 20) for _ in range(N_MAX)]
        m.mode, m.faults, m.saturated = 1, 0, 0
        if bad:
            m.tau[rng.randrange(6)] = _bad_float(rng)
    return m


def payload(channel, kind, rng):
    types = _types()
    cls = types[channel]
    if kind == "random":
        return bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 400)))
    if kind == "wrong_type":
        other = rng.choice([t for c, t in types.items() if c != channel])
        return _message(other, rng, "plain").encode()
    data = bytearray(_message(cls, rng, kind).encode())
    if kind == "truncated":
        return bytes(data[:rng.randint(0, len(data) - 1)])
    if kind == "fingerprint":
        data[rng.randrange(8)] ^= 1 << rng.randrange(8)
    return bytes(data)


def datagram(prefix, channel, data, seq, magic=MAGIC_SHORT):
    return struct.pack(">II", magic, seq & 0xFFFFFFFF) + (prefix + channel).encode() + b"\0" + data


def schedule(count):
    """The kinds of count packets of one channel, in a fixed interleaved order."""
    total = sum(w for _, w, _ in KINDS)
    out = []
    for i in range(count):
        r = i % total
        for k, w, _ in KINDS:
            if r < w:
                out.append(k)
                break
            r -= w
    return out


def flood(url, prefix, channels, count, rate, seed=1):
    group, port = parse_url(url)
    rng = random.Random(seed)
    pools = {}
    for ch in channels:
        for k, _, _ in KINDS:
            pools[(ch, k)] = [payload(ch, k, rng) for _ in range(POOL)]
    kinds = schedule(count)
    sent = {ch: {k: 0 for k, _, _ in KINDS} for ch in channels}
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
    dest = (group, port)
    batch = 64
    t0 = time.clock_gettime(time.CLOCK_MONOTONIC)
    seq = 0
    total = count * len(channels)
    for i in range(total):
        ch = channels[i % len(channels)]
        k = kinds[i // len(channels)]
        data = pools[(ch, k)][sent[ch][k] % POOL]
        magic = MAGIC_SHORT if k != "bad_magic" else rng.choice([0x4C433031, 0x4C433034, 0x12345678, 0])
        sock.sendto(datagram(prefix, ch, data, seq, magic), dest)
        seq += 1
        sent[ch][k] += 1
        if i % batch == batch - 1:
            due = t0 + (i + 1) / rate
            now = time.clock_gettime(time.CLOCK_MONOTONIC)
            if due > now:
                time.sleep(due - now)
    wall = time.clock_gettime(time.CLOCK_MONOTONIC) - t0
    sock.close()
    per = {ch: {"kinds": sent[ch],
                "undecodable": sum(v for k, v in sent[ch].items() if FATE[k] == "undecodable"),
                "decoded": sum(v for k, v in sent[ch].items() if FATE[k] == "decoded"),
                "dropped": sum(v for k, v in sent[ch].items() if FATE[k] == "dropped")}
           for ch in channels}
    return {"channels": per, "packets": total, "wall_s": wall, "rate_per_s": total / wall if wall > 0 else 0.0}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="sbms-flood", description=__doc__.splitlines()[0])
    ap.add_argument("--url", required=True)
    ap.add_argument("--prefix", default="")
    ap.add_argument("--channels", default="SBMS_STATE,SBMS_GOAL,SBMS_COMMAND")
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--rate", type=float, required=True)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    channels = [c for c in a.channels.split(",") if c]
    try:
        parse_url(a.url)
        for c in channels:
            if c not in ("SBMS_STATE", "SBMS_GOAL", "SBMS_COMMAND"):
                raise ValueError(f"--channels: {c!r} is not SBMS_STATE, SBMS_GOAL or SBMS_COMMAND")
        if a.count < 1:
            raise ValueError(f"--count: {a.count} must be >= 1")
        if not (a.rate > 0):
            raise ValueError(f"--rate: {a.rate} must be > 0")
    except ValueError as exc:
        print(f"sbms-flood: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(flood(a.url, a.prefix, channels, a.count, a.rate, a.seed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
