"""The node's wall-clock figures that the tests no longer judge (their bounds keep 10x
over a loaded machine): the Hop action's feedback rate, the ~/stop answer's latency, the
/diagnostics period and the real-time pacing of the state streams. Not collected by
pytest. After `cargo build --release` and `source launch_scripts/ros_env.sh`:

    python tests/bench_timing.py [--runs 5]
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conftest  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from test_action import HEIGHT, Client, call_stop  # noqa: E402


def stamp(m):
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def spread(values, unit=1e3, suffix=" ms"):
    return f"median {statistics.median(values) * unit:.1f}{suffix}, range {min(values) * unit:.1f}-{max(values) * unit:.1f}{suffix}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    ros = conftest.Ros()
    try:
        h = conftest.HopperNode(ros, ["-p", "leg.orientation:=vertical"])
        rates, stops = [], []
        for _ in range(args.runs):
            with Client(h) as c:
                assert c.send(mode=HEIGHT, target=0.03, hops=3).accepted
                assert c.result().result.success
                times = [t for t, _ in c.feedback]
                rates.append((len(times) - 1) / (times[-1] - times[0]))
            h.clear()
            h.send(hops=100)
            h.wait_results(1, timeout=10)
            resp, dt = call_stop(h)
            assert resp.success, resp.message
            stops.append(dt)
            time.sleep(0.3)
            h.clear()
        print(f"~/hop feedback (feedback_rate_hz 50): {spread(rates, 1, ' Hz')}")
        print(f"~/stop answered during a 100-hop run: {spread(stops)}")
        h.stop()

        h = conftest.HopperNode(ros, ["-p", "real_time_factor:=1.0"])
        drifts, lags = [], []
        for _ in range(args.runs):
            h.clear()
            _, p, _, _ = h.jump()
            s0 = stamp(p[0])
            lag = [stamp(m) - s0 - m.time for m in p]
            drifts.append(statistics.median(lag[-10:]) - statistics.median(lag[:10]))
            lags.append(max(abs(v) for v in lag))
        print(f"real-time pacing, one jump: drift {spread(drifts)}; largest lag {spread(lags)}")
        diag = conftest.Recorder(h.node, DiagnosticArray, "/diagnostics", conftest.COMMAND_QOS)
        h.wait(lambda: len(diag) >= 6, 10, "6 /diagnostics messages")
        gaps = [b - a for a, b in zip(diag.stamps, diag.stamps[1:])]
        print(f"/diagnostics period (receive times): {spread(gaps, 1, ' s')}")
        h.stop()
    finally:
        ros.shutdown()


if __name__ == "__main__":
    main()
