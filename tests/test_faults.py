"""hopper_node on a lossy network (README, "DDS robustness"): the node and a client in
separate processes, each under the faultnet LD_PRELOAD shim (tests/faultnet/faultnet.c,
built into target/faultnet/ by tests/faults.py): seeded loss, duplication and reorder of
their UDP datagrams, and blackouts through a control file. The client is rclpy (Fast DDS)
or Eclipse Cyclone DDS (tests/fault_client.py).

- 20 % loss, 10 % duplication, 10 % reorder and 10 % loss on receive, both ways: every
  command is answered once, with the exact energy of the pinned jump, and every reliable
  state sample arrives once and in order.
- A 2 s blackout in the middle of a jump: the answer and the whole trace come after it.
- A blackout past a participant lease (the client's, the node's, or both, shortened to
  2 s here): the same client is matched again and answered; the node forgot the client,
  or the client forgot the node, or both, during the blackout.
- A 25 s blackout with the default leases (Fast DDS's 20 s): the same client is answered.
"""

import re
import time

import pytest
from conftest import DOMAIN_ID, node_binary, require

require("rclpy")
require("hopper_actuator.msg")
require("cyclonedds", hint="bash launch_scripts/setup_ros_env.sh installs it (cyclonedds==11.0.1)")

import faults  # noqa: E402
from accuracy import plausible  # noqa: E402

STREAMS = ("pressures", "flows", "piston_state")


@pytest.fixture
def workdir(tmp_path):
    node_binary()
    faults.build_shim()
    return tmp_path


@pytest.fixture
def started():
    """Stops every node (it must exit 0 on SIGINT) and client at teardown."""
    nodes, clients = [], []
    yield nodes, clients
    for c in clients:
        c.close()
    for n in nodes:
        assert n.stop() == 0, f"hopper_node did not exit 0 on SIGINT:\n{n.output()}"


def start(started, ros_args=(), node_env=None, vendor="rclpy", client_env=None):
    nodes, clients = started
    node = faults.Node(DOMAIN_ID, ros_args, env=node_env)
    nodes.append(node)
    try:
        client = faults.Client(DOMAIN_ID, node.ns, vendor=vendor, env=client_env)
    except AssertionError as e:
        raise AssertionError(f"{e}\nnode log:\n{node.output()}") from None
    clients.append(client)
    return node, client


def wait_until(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def check_trace(client, results, vendor, timeout=15.0):
    """Every state sample of each answered jump, once and in order, on every stream the
    client reads (Cyclone's reads ~/pressures only)."""
    streams = STREAMS if vendor == "rclpy" else ("pressures",)

    def complete():
        st = client.stats()
        return all(st[s].get(str(r["jump_id"]), {}).get("count", 0) >= r["sample_count"]
                   for r in results for s in streams), st

    wait_until(lambda: complete()[0], timeout, "every state sample")
    time.sleep(0.2)  # a duplicate would come now
    st = complete()[1]
    for s in streams:
        assert st[s]["_jumps_in_order"], s
        for r in results:
            got = st[s][str(r["jump_id"])]
            assert got == {"count": r["sample_count"], "distinct": r["sample_count"], "in_order": True}, (
                s, r["jump_id"], got)


@pytest.mark.parametrize("vendor", ["rclpy", "cyclone"])
def test_lossy_both_ways(workdir, started, vendor):
    loss = dict(send_loss=0.2, send_dup=0.1, send_reorder=0.1, recv_loss=0.1)
    nf = faults.Faults(workdir, "node", seed=25, **loss)
    cf = faults.Faults(workdir, "client", seed=52, **loss)
    client_env = dict(cf.env)
    if vendor == "cyclone":
        # Cyclone DDS announces itself every 30 s by default; with a fifth of its
        # announcements lost, discovery would take minutes.
        client_env.update(faults.cyclone_config(10, 1))
    node, client = start(started, ["-p", "real_time_factor:=0.0"], nf.env, vendor, client_env)
    results = []

    def command(i):
        client.jump(float(i))
        # A lost command waits for the client's own repair (Fast DDS's heartbeat, 3 s).
        got = client.wait_result(float(i), 20)
        assert got, f"command {i} not answered; node log:\n{node.output()}"
        results.append(got[0])
        return got[0]

    # The client is ready when it has matched the node's writers; the node's writers
    # match the client's readers when the client's SEDP reaches them, which loss can
    # delay, and a volatile reader gets only what is written after that. Warm up until
    # one jump's trace arrived whole.
    for _ in range(5):
        r = command(len(results) + 1)
        try:
            check_trace(client, [r], vendor, timeout=3.0)
            break
        except AssertionError:
            continue
    else:
        raise AssertionError("no whole trace in 5 warm-up jumps")
    measured = [command(len(results) + 1) for _ in range(8)]
    time.sleep(0.5)  # a second answer to any command would come now
    for i, r in enumerate(results, 1):
        assert len(client.results_for(float(i))) == 1, f"command {i} answered more than once"
        assert r["success"], r["message"]
        assert r["kinetic_energy"] == faults.DEFAULT_KE  # bit for bit
    assert len({r["jump_id"] for r in results}) == len(results), "a command ran twice"
    check_trace(client, measured, vendor)
    # The faults were there: about a fifth of each side's datagrams dropped, within 4
    # binomial standard deviations of 20 % (a Cyclone DDS client sends only ~80 datagrams
    # here, so a fixed 10-35 % band failed on a fair 5 of 80).
    for f in (nf, cf):
        s = f.stats()
        n, sd = s["sent"], (s["sent"] * 0.2 * 0.8) ** 0.5
        assert n > 50, s
        plausible("dropped datagrams off 20 %, in binomial standard deviations", abs(s["dropped"] - 0.2 * n) / sd,
                  0.0, 4.0)
        assert s["dup"] > 0 and s["reordered"] > 0 and s["recv_dropped"] > 0, s


def test_blackout_mid_jump(workdir, started):
    nf = faults.Faults(workdir, "node")
    # At a tenth of real time the jump's 74 samples take 0.74 s: the blackout starts
    # 0.2 s into it and ends after the node has published the rest and its answer.
    node, client = start(started, ["-p", "real_time_factor:=0.1"], nf.env)
    client.jump(1.0)
    time.sleep(0.2)
    nf.blackout(True)
    time.sleep(2.0)
    nf.blackout(False)
    end = time.monotonic()
    got = client.wait_result(1.0, 10)
    assert got, f"no answer after the blackout; node log:\n{node.output()}"
    result, t = got
    assert result["success"] and result["kinetic_energy"] == faults.DEFAULT_KE
    # Measured 0.05-0.1 s after the end (a heartbeat period at most); 2 s keeps 10x over
    # that on a loaded machine, and would mean the repair waited for something else.
    assert t - end < 2.0, f"answered {t - end:.2f} s after the blackout"
    check_trace(client, [result], "rclpy")
    assert nf.stats()["dropped"] > 0


MODES = {
    # whose lease (2 s, announced every 0.4-0.5 s) runs out during the 4 s blackout
    "node_forgets_client": (False, True),
    "client_forgets_node": (True, False),
    "both": (True, True),
}


@pytest.mark.parametrize("vendor", ["rclpy", "cyclone"])
@pytest.mark.parametrize("mode", list(MODES))
def test_same_client_after_lease_expiry(workdir, started, vendor, mode):
    short_node_lease, short_client_lease = MODES[mode]
    nf = faults.Faults(workdir, "node")
    node_env = dict(nf.env)
    if short_node_lease:
        node_env["HOPPER_DDS_LEASE_DURATION"] = "2"
    client_env = {}
    if short_client_lease:
        client_env = (faults.fastdds_profile(workdir, 2, 0.5) if vendor == "rclpy"
                      else faults.cyclone_config(2, 0.5))
    node, client = start(started, ["--log-level", "rustdds:=info"], node_env, vendor, client_env)
    client.jump(1.0)
    assert client.wait_result(1.0, 10), "not answered before the blackout"

    nf.blackout(True)
    time.sleep(4.0)
    matched_in_blackout = client.matched()
    nf.blackout(False)
    end = time.monotonic()
    # The leases did run out: the client lost the node (its view), the node lost a
    # participant with the client's endpoints (at least two readers and a writer).
    assert matched_in_blackout != short_node_lease, "the client's view of the node"

    # Like `ros2 topic pub`, the client waits for a subscriber, then publishes once.
    wait_until(client.matched, 5.0, "the client matched with the node again")
    rematched = time.monotonic() - end
    sent = client.jump(2.0)
    # Answered 0.08 s after it was sent on an idle machine, 0.1-0.5 s after the
    # blackout's end (rediscovery waits for the next announcement); a command sent just
    # before the node's reader has matched the client's writer again comes with the
    # writer's next heartbeat, 2 s later (2 runs in about 40). That is a latency
    # (tests/bench_faults.py measures it), so the bound here is only that it comes.
    got = client.wait_result(2.0, 20)
    assert got, f"the same client is not answered after the blackout; node log:\n{node.output()}"
    result, t = got
    assert result["success"] and result["kinetic_energy"] == faults.DEFAULT_KE
    print(f"answered {t - sent:.2f} s after it was sent ({rematched:.2f} s to rematch)")
    time.sleep(0.3)
    assert len(client.results_for(2.0)) == 1, "answered twice"
    if short_client_lease:
        rematched = [tuple(map(int, m)) for m in re.findall(
            r"Rediscovered participant \S+: matching its (\d+) readers and (\d+) writers again",
            node.output(lines=100000))]
        assert any(r >= 2 and w >= 1 for r, w in rematched), rematched


def test_same_client_after_25_s_outage(workdir, started):
    """Default leases: Fast DDS announces 20 s, so the node forgets the client."""
    nf = faults.Faults(workdir, "node")
    node, client = start(started, [], nf.env)
    client.jump(1.0)
    assert client.wait_result(1.0, 10)
    nf.blackout(True)
    time.sleep(25.0)
    nf.blackout(False)
    end = time.monotonic()
    # A command every 3 s, as a user would retry. The node hears the client again with
    # its next announcement (every 3 s); a command sent before that comes with the
    # client's next heartbeat (3 s), possibly together with the next one, which the
    # node then refuses (a jump is running) with a reason: answered all the same.
    first_ok = None
    for i in range(2, 6):
        client.jump(float(i))
        got = client.wait_result(float(i), 3.0)
        if got and first_ok is None:
            first_ok = got[1] - end
    after = lambda: [r for r, t in client.results if t > end]  # noqa: E731
    wait_until(lambda: len(after()) >= 4, 10, f"4 answers after a 25 s outage (got {after()})")
    time.sleep(0.3)
    assert len(after()) == 4, after()
    ok = [r for r in after() if r["success"]]
    assert ok and all(r["kinetic_energy"] == faults.DEFAULT_KE for r in ok), after()
    assert first_ok is not None and first_ok < 10, first_ok
