#!/usr/bin/env python3
"""Closes the loop through a hopper_actuator node run with control.source external:
reads ~/piston_state, writes ~/valve_command, one command per state message.

    python3 launch_scripts/valve_controller.py pd [--target 0.05] [--kp 20] [--kd 0.5]
    python3 launch_scripts/valve_controller.py paper-jump
        [--ns /hopper_actuator] [--duration 1.0] [--timeout 30] [--quiet]

- pd: a PD position controller, u = clamp(kp*(target - x) - kd*v, -1, 1) (kp in 1/m,
  kd in s/m), that lifts the vertical leg to `target` (m) and holds it there against
  gravity. Runs for `duration` s of simulated time counted from the first state it
  answers (a free-running node's clock started with the node), then prints the last
  position and the worst error over the last quarter of that time.
- paper-jump: the paper's jump from outside: the valve fully open (u = 1) until the
  load separates (PistonState.in_contact false), then closed. Prints the JumpResult of
  that takeoff (not an older one the node latched).

Each command is stamped with the stamp of the state it answers, so the same script
drives a lock-step node (control.lockstep: true) bit-identically and a free-running one
at its state rate, whenever it joins. Needs the ROS environment (source
launch_scripts/ros_env.sh). Exit 0 when the controller did what it is for (pd: within
`--tolerance` of the target over the last quarter of its run; paper-jump: the load
took off), 1 when it did not, 2 on a timeout.
"""

import argparse
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hopper_actuator.msg import JumpResult, PistonState, ValveCommand

STATE_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
)
RESULT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
)
COMMAND_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
)


def pd_law(target, kp, kd):
    def law(state):
        return max(-1.0, min(1.0, kp * (target - state.position) - kd * state.velocity))

    return law


class PaperJump:
    """Fully open until separation, then closed."""

    def __init__(self):
        self.separated = False

    def __call__(self, state):
        if not state.in_contact and state.time > 0.0:
            self.separated = True
        return 0.0 if self.separated else 1.0


class Controller:
    def __init__(self, node, ns, law):
        self.node = node
        self.law = law
        self.last = None
        self.first = None  # the first state answered (its simulated time starts the run)
        self.steps = 0
        self.results = []
        self.on_answered = None
        self.pub = node.create_publisher(ValveCommand, f"{ns}/valve_command", COMMAND_QOS)
        node.create_subscription(PistonState, f"{ns}/piston_state", self.on_state, STATE_QOS)
        node.create_subscription(JumpResult, f"{ns}/jump_result", self.results.append, RESULT_QOS)

    def on_state(self, state):
        cmd = ValveCommand()
        cmd.header.stamp = state.header.stamp  # the state this command answers
        cmd.opening = float(self.law(state))
        self.pub.publish(cmd)
        if self.first is None:
            self.first = state
        self.last = state
        self.steps += 1
        if self.on_answered is not None:
            self.on_answered(state)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("law", choices=["pd", "paper-jump"])
    ap.add_argument("--ns", default="/hopper_actuator", help="node namespace + name")
    ap.add_argument("--target", type=float, default=0.05, help="pd: leg extension to hold (m)")
    ap.add_argument("--kp", type=float, default=20.0, help="pd: proportional gain (1/m)")
    ap.add_argument("--kd", type=float, default=0.5, help="pd: derivative gain (s/m)")
    ap.add_argument(
        "--duration", type=float, default=1.0, help="pd: simulated s to run, from the first state answered"
    )
    ap.add_argument("--tolerance", type=float, default=1e-3, help="pd: largest |x - target| that counts as held (m)")
    ap.add_argument("--timeout", type=float, default=30.0, help="wall-clock s for discovery and the run")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node("valve_controller")
    law = pd_law(args.target, args.kp, args.kd) if args.law == "pd" else PaperJump()
    ctl = Controller(node, args.ns, law)
    worst = [0.0]  # pd: the largest |x - target| over the last quarter of the run

    def judge(state):
        if args.law == "pd" and state.time - ctl.first.time >= 0.75 * args.duration:
            worst[0] = max(worst[0], abs(state.position - args.target))

    ctl.on_answered = judge
    deadline = time.monotonic() + args.timeout
    code = 2
    try:
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
            if args.law == "pd" and ctl.last is not None and ctl.last.time - ctl.first.time >= args.duration:
                err = ctl.last.position - args.target
                held = worst[0] <= args.tolerance
                print(
                    f"pd: x = {ctl.last.position:.6f} m at t = {ctl.last.time:.3f} s "
                    f"(target {args.target} m, error {err * 1e3:+.3f} mm, worst {worst[0] * 1e3:.3f} mm "
                    f"over the last {0.25 * args.duration:.3g} s) after {ctl.steps} commands: "
                    + ("held" if held else f"not held within {args.tolerance * 1e3:g} mm")
                )
                code = 0 if held else 1
                break
            # Only a takeoff of this controller's run: a result the node latched before
            # (transient_local) took off before the first state it answered.
            live = [
                r
                for r in ctl.results
                if r.success and r.hop >= 1 and ctl.first is not None and r.separation_time >= ctl.first.time
            ]
            if args.law == "paper-jump" and live:
                print(live[0].message)
                code = 0
                break
        else:
            print(f"valve_controller: timed out after {args.timeout} s ({ctl.steps} states)", file=sys.stderr)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
