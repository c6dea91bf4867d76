#!/usr/bin/env python3
"""Soak: hopper_node jumping back to back for N minutes, nothing lost, memory flat.

    source launch_scripts/ros_env.sh && python3 tests/soak.py --minutes 60

Runs target/release/hopper_node at `state_rate_hz:=1000.0 real_time_factor:=1.0` with
`record.path` set (and `record.max_bag_duration`, `--max-bag-duration`, 60 s unless told:
every jump is flushed as a closed chunk, whose index entry the MCAP writer keeps until
the file closes, and a split closes it), and an rclpy subscriber on every stream it publishes (Pressures,
Flows, PistonState at 1 kHz, JumpResult). It sends default jumps back to back, each as
soon as the last one's samples are in, until N minutes are up, and reports:
- samples published (JumpResult.sample_count per stream) and received, and the difference
  (lost: must be 0);
- the node's resident memory (VmRSS from /proc) every minute, and its growth after the
  first minute, extrapolated to an hour (must be under 0.5 MiB per hour; judged only on
  runs of 5 minutes or more, where a page or two of allocator slack is not the trend);
- the node's CPU time per jump (utime + stime from /proc);
- the bag's message count per topic (metadata.yaml, over all its files), which must equal
  what was published.
Exits 1 if anything is lost, the bag disagrees, or the memory grows. Not collected by
pytest (no test_ prefix); tests/run_all.sh runs it for 1 minute.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import yaml  # noqa: E402

from conftest import HopperNode, Ros  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")
MIB = 1024 * 1024
STREAMS = ("pressures", "flows", "piston")


def cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK  # utime, stime


def rss_bytes(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS")


def soak(ros, minutes, bag, max_bag_duration):
    args = ["-p", "state_rate_hz:=1000.0", "-p", "real_time_factor:=1.0", "-p", f"record.path:={bag}",
            "-p", f"record.max_bag_duration:={float(max_bag_duration)}"]
    h = HopperNode(ros, args)
    pid = h.proc.pid
    published = dict.fromkeys(STREAMS, 0)
    received = dict.fromkeys(STREAMS, 0)
    jumps = refused = 0
    rss = [(0.0, rss_bytes(pid))]
    t0 = time.monotonic()
    c0 = cpu_seconds(pid)
    next_mark = 60.0
    try:
        while time.monotonic() - t0 < minutes * 60.0:
            result, *streams = h.jump(timeout=30.0)
            if not result.success:
                refused += 1
                continue
            jumps += 1
            for name, got in zip(STREAMS, streams):
                published[name] += result.sample_count
                received[name] += len(got)
            elapsed = time.monotonic() - t0
            if elapsed >= next_mark:
                rss.append((elapsed, rss_bytes(pid)))
                print(
                    f"{elapsed / 60:5.1f} min: {jumps} jumps, RSS {rss[-1][1] / MIB:.2f} MiB, "
                    f"lost {sum(published.values()) - sum(received.values())}",
                    flush=True,
                )
                next_mark += 60.0
        cpu = cpu_seconds(pid) - c0
        wall = time.monotonic() - t0
        rss.append((wall, rss_bytes(pid)))
    finally:
        code, err = h.stop()
    assert code == 0, err
    return dict(
        jumps=jumps, refused=refused, published=published, received=received, rss=rss, cpu=cpu, wall=wall
    )


def bag_counts(bag):
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=1.0, help="how long to jump (min)")
    ap.add_argument("--max-bag-duration", type=float, default=60.0,
                    help="record.max_bag_duration (s): split the bag this often; 0 = one file")
    args = ap.parse_args()
    ros = Ros()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / "soak"
            r = soak(ros, args.minutes, bag, args.max_bag_duration)
            counts = bag_counts(bag)
            size = sum(f.stat().st_size for f in bag.iterdir())
            files = len(list(bag.glob("*.mcap")))
    finally:
        ros.shutdown()

    ok = True
    sent, got = sum(r["published"].values()), sum(r["received"].values())
    print(
        f"{r['jumps']} jumps in {r['wall'] / 60:.1f} min ({r['refused']} refused); "
        f"samples published {sent}, received {got}, lost {sent - got}"
    )
    ok &= sent == got and r["refused"] == 0
    print(f"node CPU {r['cpu'] / max(r['jumps'], 1) * 1e3:.1f} ms per jump ({r['cpu'] / r['wall'] * 100:.1f} % of a core)")
    first = next(((t, b) for t, b in r["rss"] if t >= 60.0), None)
    last = r["rss"][-1]
    print("RSS " + ", ".join(f"{t / 60:.0f} min {b / MIB:.2f} MiB" for t, b in r["rss"]))
    if first is not None and last[0] - first[0] >= 240.0:
        growth = (last[1] - first[1]) / ((last[0] - first[0]) / 3600.0)
        print(f"RSS growth after the first minute: {growth / MIB:+.3f} MiB per hour (limit 0.5)")
        ok &= growth < 0.5 * MIB
    else:
        print("RSS growth: not judged (under 5 minutes)")
    topics = {
        "pressures": "/hopper_actuator/pressures",
        "flows": "/hopper_actuator/flows",
        "piston": "/hopper_actuator/piston_state",
    }
    for name, topic in topics.items():
        n = counts.get(topic, 0)
        print(f"bag {topic}: {n} messages, published {r['published'][name]}")
        ok &= n == r["published"][name]
    n = counts.get("/hopper_actuator/jump_result", 0)
    print(f"bag /hopper_actuator/jump_result: {n}, jumps {r['jumps'] + r['refused']}; bag {size / 1e6:.1f} MB "
          f"in {files} file(s)")
    ok &= n == r["jumps"] + r["refused"]
    print("soak OK" if ok else "SOAK FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
