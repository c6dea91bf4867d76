"""Bursts at real_time_factor 0 (issue 12, item 2): a 3-hop TARGET_HEIGHT command on the
vertical leg sends all of its samples (~680 per stream and hop) at once. Seen from a
fresh rclpy subscriber with the default QoS of `ros2 topic echo` but a depth of one
hop (reliable, volatile, keep_last 1000): the time from the command to the last sample
of each stream, as Fast DDS received it (rmw's `received_timestamp` of the sample: the
DDS delivery) and as the rclpy callback got it (Python's executor takes ~0.2 ms per
message here, so 1,900 messages take ~0.4 s whatever DDS does), and the kernel's UDP
RcvbufErrors counter (datagrams dropped because a socket's receive buffer was full)
over the command. Not collected by pytest:

    python tests/burst.py [--commands 10] [--before BIN]
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conftest  # noqa: E402


def rcvbuf_errors():
    with open("/proc/net/snmp") as f:
        rows = [line.split() for line in f if line.startswith("Udp:")]
    return int(rows[1][rows[0].index("RcvbufErrors")])


def own_udp_drops():
    """Datagrams the kernel dropped at this process's own UDP sockets (the rclpy
    subscribers' receive buffers were full): /proc/net/udp's per-socket drop counter,
    summed over the sockets this process holds. Unlike RcvbufErrors it counts no other
    process on the machine."""
    inodes = set()
    for fd in Path("/proc/self/fd").iterdir():
        try:
            link = fd.readlink().as_posix()
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    total = 0
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            cols = line.split()
            if cols[9] in inodes:
                total += int(cols[-1])
    return total


class Received:
    """rmw's receive time (ns, wall clock) of every sample on one stream."""

    def __init__(self, node, msg_type, topic):
        self.stamps = []
        self.sub = node.create_subscription(msg_type, topic, self._cb, conftest.STATE_QOS)

    def _cb(self, msg, info):
        self.stamps.append(info["received_timestamp"])


def vertical(ros, binary=None, ns="/hopper_actuator"):
    from hopper_actuator.msg import Flows, PistonState, Pressures

    args = ["-p", "leg.orientation:=vertical", "-p", "real_time_factor:=0.0"]
    if ns != "/hopper_actuator":
        args += ["-r", f"__ns:={ns.rsplit('/', 1)[0]}"]
    h = conftest.HopperNode(ros, args, namespace=ns, binary=binary)
    h.received = [Received(h.node, t, f"{ns}/{n}") for t, n in
                  ((Pressures, "pressures"), (Flows, "flows"), (PistonState, "piston_state"))]
    conftest.wait_for(lambda: all(r.sub.get_publisher_count() > 0 for r in h.received), 10, "matching")
    time.sleep(0.3)
    return h


def one_command(h, timeout=20.0):
    """(ms from the command to the last sample of the slowest stream as DDS received it,
    and as the rclpy callback got it; RcvbufErrors increase; samples published per
    stream; fewest received on a stream; datagrams dropped at this process's sockets)."""
    from conftest import JumpCommand

    h.clear()
    for r in h.received:
        r.stamps.clear()
    e0, d0 = rcvbuf_errors(), own_udp_drops()
    wall0 = time.time_ns()
    t0 = time.monotonic()
    h.send(mode=JumpCommand.MODE_TARGET_HEIGHT, target=0.03, hops=3)
    results = h.wait_results(3, timeout)
    n = sum(r.sample_count for r in results[-3:])
    # Until every sample is there, or nothing more arrives for 1 s.
    counts, still = None, time.monotonic()
    while time.monotonic() - still < 1.0:
        now = (len(h.pressures), len(h.flows), len(h.piston))
        if min(now) >= n and min(len(r.stamps) for r in h.received) >= n:
            break
        if now != counts:
            counts, still = now, time.monotonic()
        time.sleep(0.02)
    last = max(max(r.stamps) for r in (h.pressures, h.flows, h.piston))
    dds_last = max(max(r.stamps) for r in h.received)
    got = min(len(h.pressures), len(h.flows), len(h.piston))
    return ((dds_last - wall0) / 1e6, (last - t0) * 1e3, rcvbuf_errors() - e0, n, got,
            own_udp_drops() - d0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--commands", type=int, default=10)
    ap.add_argument("--before", help="a second hopper_node binary, run interleaved")
    args = ap.parse_args()
    # Depth of one hop, as the issue asks ("depth >= one jump").
    conftest.STATE_QOS.depth = 1000
    ros = conftest.Ros(single_threaded=True)
    nodes = {"this build": vertical(ros)}
    if args.before:
        nodes["before"] = vertical(ros, args.before, "/before/hopper_actuator")
    try:
        out = {k: [] for k in nodes}
        for label, h in nodes.items():
            h.jump()  # warm-up
        for _ in range(args.commands):
            for label, h in nodes.items():
                out[label].append(one_command(h))
        for label, rows in out.items():
            dds = [r[0] for r in rows]
            cb = [r[1] for r in rows]
            errs = [r[2] for r in rows]
            print(f"{label}: {rows[0][3]} samples per stream and command, fewest received "
                  f"{min(r[4] for r in rows)}; last sample received by DDS after median "
                  f"{statistics.median(dds):.1f} ms, max {max(dds):.1f} ms (each: {[round(x) for x in dds]}); "
                  f"in the rclpy callback after median {statistics.median(cb):.0f} ms; "
                  f"RcvbufErrors per command {errs} (total {sum(errs)}, system-wide); dropped at "
                  f"this subscriber's sockets {sum(r[5] for r in rows)}")
    finally:
        for h in nodes.values():
            h.stop()
        ros.shutdown()


if __name__ == "__main__":
    main()
