"""Nodes stay on this host unless told otherwise: an LCM URL that reaches beyond it (udpm
with ttl > 0, or a provider other than udpm/memq/file) is refused with one line and exit
status 2, unless --allow-network is given (LCM has no authentication)."""

import subprocess

import pytest

from sbms_tools import rig

MODEL = str(rig.MODEL)
BIN = rig.BIN_DIR
pytestmark = pytest.mark.skipif(not (BIN / "sbms-goal").exists(), reason="not built")

NODES = {
    "sbms-controller": ["--model", MODEL],
    "sbms-plant": ["--model", MODEL],
    "sbms-goal": ["--goal", "0,0,0,0,0,0"],
    "sbms-lcm-log": ["/dev/null"],
}


@pytest.mark.parametrize("node", sorted(NODES))
@pytest.mark.parametrize("url", ["udpm://239.255.76.67:7667?ttl=1", "udpm://239.255.76.67:7667?recv_buf_size=1000&ttl=32",
                                 "tcpq://localhost:7700"])
@pytest.mark.req("SBMS-NODE-002")
def test_a_url_beyond_this_host_is_refused(node, url):
    r = subprocess.run([str(BIN / node), "--lcm-url", url, *NODES[node]], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--allow-network" in lines[0] and url in lines[0], r.stderr


@pytest.mark.parametrize("env_url", ["udpm://239.255.76.67:7667?ttl=2"])
@pytest.mark.req("SBMS-NODE-002")
def test_the_default_url_from_the_environment_is_checked_too(env_url):
    r = subprocess.run([str(BIN / "sbms-controller"), "--model", MODEL], capture_output=True, text=True, timeout=10,
                       env={"LCM_DEFAULT_URL": env_url, "PATH": "/usr/bin:/bin"})
    assert r.returncode == 2 and env_url in r.stderr, r.stderr


@pytest.mark.req("SBMS-NODE-002")
def test_memq_is_accepted():
    # (udpm with ttl=0 is what every SIL test uses, inside its private network namespace)
    for url in ("memq://",):
        r = subprocess.run([str(BIN / "sbms-goal"), "--lcm-url", url, "--goal", "0,0,0,0,0,0"], capture_output=True,
                           text=True, timeout=10, env={"HOME": "/tmp", "PATH": "/usr/bin:/bin"})
        assert r.returncode == 0, (url, r.stderr)
