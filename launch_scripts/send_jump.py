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


def set_parameters(node, ns, assignments, timeout):
    """Sets NAME:=VALUE parameters on the node through its parameter services."""
    import yaml
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    params = []
    for a in assignments:
        name, sep, value = a.partition(":=")
        if not sep:
            print(f"send_jump: --set needs NAME:=VALUE, got {a!r}", file=sys.stderr)
            return 2
        params.append(Parameter(name, value=yaml.safe_load(value)))
    client = AsyncParameterClient(node, ns)
    if not client.wait_for_services(timeout_sec=timeout):
        print(f"send_jump: no parameter services on {ns}", file=sys.stderr)
        return 2
    future = client.set_parameters(params)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    for p, r in zip(params, future.result().results):
        if not r.successful:
            print(f"send_jump: {p.name} refused: {r.reason}", file=sys.stderr)
            return 1
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", default="/hopper_actuator", help="node namespace + name")
    ap.add_argument("--mode", type=int, default=JumpCommand.MODE_MAX_EFFORT)
    ap.add_argument("--target", type=float, default=0.0, help="m/s or m, by mode")
    ap.add_argument("--hops", type=int, default=0)
    ap.add_argument("--auto-precharge", action="store_true")
    ap.add_argument("--timeout", type=float, default=30.0, help="s for discovery and the result")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="set a node parameter before the jump (YAML value, e.g. accumulator.enabled:=false); repeatable",
    )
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
    if args.set and set_parameters(node, ns, args.set, args.timeout) != 0:
        node.destroy_node()
        rclpy.shutdown()
        return 1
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
