"""Benchmark of the live node (control.source external) with an rclpy controller.

Not collected by pytest. Run after `cargo build --release` and
`source launch_scripts/ros_env.sh`:

    python tests/bench_live.py [--seconds 5]

The controller answers every ~/piston_state with a ~/valve_command stamped with that
state's stamp, from an rclpy callback (the vertical leg resting on its stop under a
reversed valve, so the physics is the same every step and only the loop is measured).
Each answer carries a distinct opening, so the node's next state shows whether it was in
time.

1. Free-running at 1 kHz (--rate), real time: state published (its header.stamp, node's wall
   clock) -> the controller's command published, p50 / p99; missed periods = steps whose
   state does not carry the answer to the step before (the command came too late for the
   zero-order hold of that period).
2. Lock-step: steps per second with the same controller.
"""

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conftest  # noqa: E402


def pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]


class Answer:
    """Answers state k with opening -0.5 - 1e-4 * (k % 1000)."""

    def __init__(self, node, ns):
        from hopper_actuator.msg import PistonState, ValveCommand

        self.ValveCommand = ValveCommand
        self.rows = []  # (time, valve_opening, stamp_s, answered_at_wall)
        self.pub = node.create_publisher(ValveCommand, f"{ns}/valve_command", conftest.COMMAND_QOS)
        self.sub = node.create_subscription(PistonState, f"{ns}/piston_state", self.on_state, conftest.STATE_QOS)

    @staticmethod
    def opening(t):
        return -0.5 - 1e-4 * (round(t * 1000) % 1000)

    def on_state(self, s):
        c = self.ValveCommand()
        c.header.stamp = s.header.stamp
        c.opening = self.opening(s.time)
        self.pub.publish(c)
        self.rows.append((s.time, s.valve_opening, s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec, time.time()))


def measure(ros_args, seconds, executor="single"):
    """Starts hopper_node with ros_args and one bare rclpy node (nothing else subscribed,
    spun in this thread by rclpy's SingleThreadedExecutor, or by its EventsExecutor
    (`rclpy.experimental`, C++ event queue) with `executor="events"`); the rows of
    `seconds` of wall time after a 1 s warm-up, and the wall time they took."""
    import rclpy

    env = dict(os.environ, ROS_DOMAIN_ID=str(conftest.DOMAIN_ID))
    proc = subprocess.Popen([str(conftest.NODE_BIN), "--ros-args", *ros_args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=conftest.DOMAIN_ID)
    node = rclpy.create_node("bench_live", context=ctx)
    if executor == "events":
        from rclpy.experimental import EventsExecutor

        ex = EventsExecutor(context=ctx)
    else:
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    a = Answer(node, "/hopper_actuator")
    try:
        end = time.monotonic() + 15
        while a.pub.get_subscription_count() == 0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        warm = time.monotonic() + 1.0
        while time.monotonic() < warm:
            ex.spin_once(timeout_sec=0.01)
        first, w0 = len(a.rows), time.monotonic()
        stop = w0 + seconds
        while time.monotonic() < stop:
            ex.spin_once(timeout_sec=0.01)
        w1 = time.monotonic()
        return a.rows[first:], w1 - w0
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="wall-clock s per measurement")
    ap.add_argument("--rate", type=float, default=1000.0, help="state_rate_hz of the free-running loop (Hz)")
    ap.add_argument("--executors", default="single,events",
                    help="rclpy executors to measure, comma-separated: single (SingleThreadedExecutor), "
                         "events (rclpy.experimental.EventsExecutor)")
    args = ap.parse_args()
    conftest.node_binary()
    base = ("-p", "control.source:=external", "-p", "leg.orientation:=vertical")
    free = base + ("-p", f"state_rate_hz:={args.rate}")

    for executor in args.executors.split(","):
        rows, wall = measure(free, args.seconds, executor)
        trip = [(w - st) * 1e3 for (_, _, st, w) in rows]
        pairs = list(zip(rows, rows[1:]))
        missed = sum(1 for (p, q) in pairs if abs(q[1] - Answer.opening(p[0])) > 1e-12)
        print(
            f"{executor} executor, free-running {args.rate:.0f} Hz: {len(rows)} states in {wall:.1f} s; "
            f"state -> command p50 {statistics.median(trip):.3f} ms, p99 {pct(trip, 99):.3f} ms, "
            f"max {max(trip):.3f} ms; missed periods {missed} of {len(pairs)} "
            f"({100.0 * missed / max(1, len(pairs)):.2f} %)"
        )
        rows, wall = measure(base + ("-p", "control.lockstep:=true"), args.seconds, executor)
        late = sum(1 for (p, q) in zip(rows, rows[1:]) if abs(q[1] - Answer.opening(p[0])) > 1e-12)
        print(f"{executor} executor, lock-step: {len(rows) / wall:.0f} steps/s ({len(rows)} steps "
              f"in {wall:.1f} s), {late} steps without their answer")


if __name__ == "__main__":
    main()
