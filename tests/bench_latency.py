"""Latency and delivery benchmark of hopper_node, seen from an rclpy subscriber.

Not collected by pytest. Run after `cargo build --release` and
`source launch_scripts/ros_env.sh`:

    python tests/bench_latency.py [--jumps 30]

1. Command latency: from publishing a JumpCommand to receiving the first Pressures
   sample (includes simulating the jump and its no-accumulator baseline), N jumps at
   real_time_factor 0; p50 / p99 / max.
2. Delivery at 1 kHz, real time (real_time_factor 1): samples received vs. published on
   each of the three state streams over N jumps, and the inter-arrival jitter.
3. Burst at real_time_factor 0 and 10 kHz (~730 samples per stream in a few ms): loss.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conftest  # noqa: E402


def pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]


def ms(v):
    return f"{v * 1e3:.2f} ms"


def run_jumps(h, n, timeout=10.0):
    """n jumps one after the other; per jump (latency, result, counts, pressure rx times)."""
    out = []
    for _ in range(n):
        h.clear()
        t0 = time.monotonic()
        h.send()
        result = h.wait_results(1, timeout)[-1]
        assert result.success, result.message
        conftest.wait_for(
            lambda: min(len(h.pressures), len(h.flows), len(h.piston)) >= result.sample_count,
            timeout,
            "all samples",
        )
        time.sleep(0.02)
        with h.pressures.lock:
            rx = list(h.pressures.stamps)
            # publish (header.stamp) -> rclpy callback, per sample
            delay = [w - (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
                     for w, m in zip(h.pressures.wall, h.pressures.messages)]
        counts = (len(h.pressures), len(h.flows), len(h.piston))
        out.append((rx[0] - t0, result, counts, rx, delay))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jumps", type=int, default=30)
    ap.add_argument("--executor", choices=["single", "multi"], default="single",
                    help="rclpy executor of the subscriber (default: single, the faster)")
    args = ap.parse_args()
    if not conftest.NODE_BIN.exists():
        sys.exit(f"{conftest.NODE_BIN} missing: cargo build --release")

    ap_single = args.executor == "single"
    ros = conftest.Ros(single_threaded=ap_single)
    try:
        print(
            f"hopper_node {conftest.NODE_BIN}, ROS_DOMAIN_ID {conftest.DOMAIN_ID}, N = {args.jumps}, "
            f"rclpy {args.executor}-threaded executor"
        )

        h = conftest.HopperNode(ros, ["-p", "real_time_factor:=0.0"])
        h.jump()  # warm-up
        runs = run_jumps(h, args.jumps)
        lat = [r[0] for r in runs]
        print(
            f"command -> first Pressures (rtf 0): p50 {ms(pct(lat, 50))}, p99 {ms(pct(lat, 99))}, "
            f"max {ms(max(lat))}, mean {ms(statistics.mean(lat))}"
        )
        print(f"  code 0 on SIGINT: {h.stop()[0] == 0}")

        h = conftest.HopperNode(ros, ["-p", "real_time_factor:=1.0"])
        runs = run_jumps(h, args.jumps)
        sent = sum(r[1].sample_count for r in runs)
        got = [sum(r[2][i] for r in runs) for i in range(3)]
        gaps = [b - a for r in runs for a, b in zip(r[3], r[3][1:])]
        lat = [r[0] for r in runs]
        print(
            f"1 kHz real time: {sent} samples per stream published over {args.jumps} jumps; received "
            f"pressures {got[0]}, flows {got[1]}, piston_state {got[2]} (lost {3 * sent - sum(got)})"
        )
        print(
            f"  inter-arrival: p50 {ms(pct(gaps, 50))}, p99 {ms(pct(gaps, 99))}, max {ms(max(gaps))}; "
            f"command -> first sample p50 {ms(pct(lat, 50))}"
        )
        spans = [r[3][-1] - r[3][0] for r in runs]
        delay = [d for r in runs for d in r[4]]
        print(
            f"  first -> last sample: {ms(statistics.mean(spans))} mean for a "
            f"{ms(runs[0][1].separation_time)} jump; publish -> callback per sample "
            f"p50 {ms(pct(delay, 50))}, p99 {ms(pct(delay, 99))}"
        )
        print(f"  code 0 on SIGINT: {h.stop()[0] == 0}")

        h = conftest.HopperNode(ros, ["-p", "real_time_factor:=0.0", "-p", "state_rate_hz:=10000.0"])
        runs = run_jumps(h, 10)
        sent = sum(r[1].sample_count for r in runs)
        got = [sum(r[2][i] for r in runs) for i in range(3)]
        spans = [r[3][-1] - r[3][0] for r in runs]
        print(
            f"10 kHz burst (rtf 0): {sent} samples per stream over 10 jumps; received {got} "
            f"(lost {3 * sent - sum(got)}); burst received in {ms(statistics.mean(spans))} mean"
        )
        print(f"  code 0 on SIGINT: {h.stop()[0] == 0}")
    finally:
        ros.shutdown()


if __name__ == "__main__":
    main()
