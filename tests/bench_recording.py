#!/usr/bin/env python3
"""CPU cost of the node's recorder at 10 kHz, and whether it drops anything.

    source launch_scripts/ros_env.sh && python3 tests/bench_recording.py [--jumps 3]

Runs target/release/hopper_node at `state_rate_hz:=10000.0 real_time_factor:=1.0`
(three state streams at 10 kHz in real time), once without and once with
`record.path`, sends the same jumps, and reports the node's CPU time per jump from
/proc/<pid>/stat (utime + stime) and, with recording on, that each topic's count in
metadata.yaml equals what the node published (JumpResult.sample_count per jump).
Not collected by pytest (no test_ prefix).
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


def cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK  # utime, stime


def run(ros, jumps, bag=None):
    args = ["-p", "state_rate_hz:=10000.0", "-p", "real_time_factor:=1.0"]
    if bag:
        args += ["-p", f"record.path:={bag}"]
    h = HopperNode(ros, args)
    per_jump = []
    results = []
    try:
        for _ in range(jumps):
            c0, w0 = cpu_seconds(h.proc.pid), time.monotonic()
            result, pressures, flows, piston = h.jump(timeout=30.0)
            c1, w1 = cpu_seconds(h.proc.pid), time.monotonic()
            assert result.success, result.message
            assert min(len(pressures), len(flows), len(piston)) == result.sample_count
            per_jump.append((c1 - c0, w1 - w0))
            results.append(result)
    finally:
        code, err = h.stop()
    assert code == 0, err
    return per_jump, results


def pacing(bag):
    """Per jump: (log-time span of its Pressures, largest gap between two) in s, to see
    that the recorded stream kept real time."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    times = {}
    (f,) = bag.glob("*.mcap")
    with f.open("rb") as io:
        reader = make_reader(io, decoder_factories=[DecoderFactory()])
        for _, _, m, p in reader.iter_decoded_messages(topics=["/hopper_actuator/pressures"]):
            times.setdefault(p.jump_id, []).append(m.log_time * 1e-9)
    return [(t[-1] - t[0], max(b - a for a, b in zip(t, t[1:]))) for t in times.values()]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jumps", type=int, default=10, help="per run; CPU ticks are 10 ms, so average many")
    args = ap.parse_args()
    ros = Ros()
    try:
        off, _ = run(ros, args.jumps)
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / "bench"
            on, results = run(ros, args.jumps, bag)
            meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
            published = sum(r.sample_count for r in results)
            size = sum(f.stat().st_size for f in bag.iterdir())
            spans = pacing(bag)
    finally:
        ros.shutdown()

    streamed = results[0].sample_count / 10_000.0  # s of real-time publishing per jump

    def row(name, data):
        cpu = [c for c, _ in data]
        wall = [w for _, w in data]
        mean_cpu = sum(cpu) / len(cpu)
        mean_wall = sum(wall) / len(wall)
        print(f"{name:14s} node CPU {mean_cpu * 1e3:6.1f} ms/jump ({mean_cpu / streamed * 100:5.1f} % of a core "
              f"while streaming {streamed * 1e3:.1f} ms); command to last sample received {mean_wall * 1e3:6.1f} ms")
        return mean_cpu

    print(f"{results[0].sample_count} samples per jump x 3 streams at 10 kHz, real time, {args.jumps} jumps each")
    c_off = row("recording off", off)
    c_on = row("recording on", on)
    print(f"recorder cost  {(c_on - c_off) * 1e3:+.1f} ms CPU per jump "
          f"({(c_on - c_off) / (3 * results[0].sample_count) * 1e6:+.2f} us per message)")
    span = sum(a for a, _ in spans) / len(spans)
    gap = max(g for _, g in spans)
    print(f"recorded pacing: Pressures span {span * 1e3:.1f} ms per jump (simulated {(results[0].sample_count - 1) / 10:.1f} ms), "
          f"largest gap {gap * 1e3:.2f} ms")
    ok = True
    for topic in ("pressures", "flows", "piston_state"):
        n = counts[f"/hopper_actuator/{topic}"]
        print(f"bag {topic:13s} {n} messages, published {published}")
        ok &= n == published
    print(f"bag jump_result {counts['/hopper_actuator/jump_result']}, jump {counts['/hopper_actuator/jump']}, "
          f"rosout {counts['/rosout']}; {size / 1e6:.2f} MB")
    ok &= counts["/hopper_actuator/jump_result"] == args.jumps and counts["/hopper_actuator/jump"] == args.jumps
    print("no message dropped" if ok else "MISMATCH: the bag does not hold what was published")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
