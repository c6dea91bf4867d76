#!/usr/bin/env python3
"""Sends one JumpCommand to a running hopper_actuator node and waits for its JumpResult.

    python3 launch_scripts/send_jump.py [--ns /hopper_actuator] [--mode 0] [--target 0]
                                        [--timeout 30]

Needs the ROS environment (source launch_scripts/ros_env.sh). Exit 0 when the jump
succeeded; prints the result's summary line.
"""

import argparse
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hopper_actuator.msg import JumpCommand, JumpResult


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", default="/hopper_actuator", help="node namespace + name")
    ap.add_argument("--mode", type=int, default=JumpCommand.MODE_MAX_EFFORT)
    ap.add_argument("--target", type=float, default=0.0, help="m/s or m, by mode")
    ap.add_argument("--hops", type=int, default=0)
    ap.add_argument("--auto-precharge", action="store_true")
    ap.add_argument("--timeout", type=float, default=30.0, help="s for discovery and the result")
    args = ap.parse_args()
    ns = args.ns.rstrip("/")

    rclpy.init()
    node = rclpy.create_node("hopper_send_jump")
    results = []
    result_qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
    )
    command_qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
    )
    node.create_subscription(JumpResult, f"{ns}/jump_result", results.append, result_qos)
    pub = node.create_publisher(JumpCommand, f"{ns}/jump", command_qos)
    deadline = time.monotonic() + args.timeout
    try:
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                print(f"send_jump: no subscriber on {ns}/jump", file=sys.stderr)
                return 2
            rclpy.spin_once(node, timeout_sec=0.05)
        # Let the reliable handshake finish, and drop a latched result of an earlier jump.
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        results.clear()
        cmd = JumpCommand()
        cmd.mode = args.mode
        cmd.target = args.target
        cmd.hops = args.hops
        cmd.auto_precharge = args.auto_precharge
        pub.publish(cmd)
        while not results:
            if time.monotonic() > deadline:
                print(f"send_jump: no JumpResult on {ns}/jump_result", file=sys.stderr)
                return 2
            rclpy.spin_once(node, timeout_sec=0.05)
        r = results[-1]
        # The whole JumpResult, as `ros2 topic echo` would show it.
        for field in r.get_fields_and_field_types():
            value = getattr(r, field)
            if field == "header":
                value = f"{{stamp: {value.stamp.sec}.{value.stamp.nanosec:09d}, frame_id: '{value.frame_id}'}}"
            print(f"{field}: {value}")
        print(r.message if r.success else f"refused: {r.message}", file=sys.stderr)
        return 0 if r.success else 1
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
