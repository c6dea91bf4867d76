#!/usr/bin/env python3
"""A stand-in for the few `ros2` CLI commands the README types, on rclpy, for a machine
without ros2cli (it is not installable here). It takes the same arguments and prints
what ros2cli prints for them, so a test can run a README line as typed with `ros2`
replaced by `python tests/ros2_cli.py`:

    ros2 topic pub [--once | -r RATE | -t TIMES] [-w N] TOPIC TYPE [VALUES]
    ros2 topic echo [--once] [--field FIELD] TOPIC [TYPE]
    ros2 service call SERVICE TYPE [VALUES]
    ros2 param set NODE NAME VALUE
    ros2 param get NODE NAME

VALUES is YAML, as for ros2cli (`"{opening: 0.2}"`). `topic pub` publishes with ros2cli's
default QoS (reliable, volatile, keep_last 1) at RATE Hz (default 1) until Ctrl-C, or
TIMES messages, or once; like ros2cli it first waits for a matching subscription.
`topic echo` finds the type from the graph when it is not given, subscribes reliable
when every publisher is (best effort otherwise), and prints each message (or FIELD of
it, dotted for sub-fields) followed by `---`, as ros2cli does; `--once` exits after the
first."""

import argparse
import importlib
import signal
import sys
import time

import rclpy
import yaml
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def message_type(name):
    pkg, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


def fill(msg, values):
    """Sets the fields of `msg` from a YAML mapping, recursively (set_message_fields)."""
    for k, v in (values or {}).items():
        if not hasattr(msg, k):
            raise SystemExit(f"Failed to populate field: '{type(msg).__name__}' object has no attribute '{k}'")
        cur = getattr(msg, k)
        if isinstance(v, dict):
            fill(cur, v)
        elif isinstance(cur, float):
            setattr(msg, k, float(v))
        else:
            setattr(msg, k, v)
    return msg


def spin_until(node, done, timeout):
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    return done()


def topic_pub(node, a):
    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
    )
    msg = fill(message_type(a.type)(), yaml.safe_load(a.values) if a.values else {})
    pub = node.create_publisher(type(msg), a.topic, qos)
    print("publisher: beginning loop", flush=True)
    want = a.wait_matching_subscriptions
    if not spin_until(node, lambda: pub.get_subscription_count() >= want, 30.0):
        print(f"timed out waiting for {want} subscription(s) on {a.topic}", file=sys.stderr)
        return 1
    times = 1 if a.once else a.times
    period = 1.0 / a.rate
    n = 0
    next_t = time.monotonic()
    while times == 0 or n < times:
        pub.publish(msg)
        n += 1
        if n <= 3 or a.once:
            print(f"publishing #{n}: {msg!r}\n", flush=True)
        next_t += period
        rclpy.spin_once(node, timeout_sec=max(0.0, next_t - time.monotonic()))
    if a.once:
        # ros2cli keeps the publisher a moment so that a reliable reader gets it.
        spin_until(node, lambda: False, 0.5)
    return 0


def topic_type(node, topic, timeout=30.0):
    """The type of `topic` once a publisher of it is seen: (module type, reliable?)."""
    found = {}

    def seen():
        for name, types in node.get_topic_names_and_types():
            if name == topic and types:
                infos = node.get_publishers_info_by_topic(topic)
                if infos:
                    found["type"] = types[0]
                    found["reliable"] = all(
                        i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
                    return True
        return False

    if not spin_until(node, seen, timeout):
        return None, None
    return message_type(found["type"]), found["reliable"]


def echo_text(value, indent=""):
    """A message or field as ros2cli's echo prints it (YAML, floats as Python repr)."""
    if hasattr(value, "get_fields_and_field_types"):
        lines = []
        for name in value.get_fields_and_field_types():
            v = getattr(value, name)
            if hasattr(v, "get_fields_and_field_types"):
                lines.append(f"{indent}{name}:")
                lines.append(echo_text(v, indent + "  "))
            else:
                lines.append(f"{indent}{name}: {v!r}" if isinstance(v, str) else f"{indent}{name}: {v}")
        return "\n".join(lines)
    return f"{indent}{value}"


def topic_echo(node, a):
    typ, reliable = (message_type(a.type), True) if a.type else topic_type(node, a.topic)
    if typ is None:
        print(f"WARNING: topic [{a.topic}] does not appear to be published yet", file=sys.stderr)
        return 1
    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
    )
    got = []

    def on_message(msg):
        if a.once and got:
            return
        got.append(msg)
        value = msg
        for part in (a.field.split(".") if a.field else []):
            value = getattr(value, part)
        print(echo_text(value) + "\n---", flush=True)

    node.create_subscription(typ, a.topic, on_message, qos)
    while not (a.once and got):
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def service_call(node, a):
    srv = message_type(a.type)
    req = fill(srv.Request(), yaml.safe_load(a.values) if a.values else {})
    cli = node.create_client(srv, a.service)
    printed = False
    while not cli.wait_for_service(timeout_sec=1.0):
        if not printed:
            print("waiting for service to become available...", flush=True)
            printed = True
    print(f"requester: making request: {req!r}\n", flush=True)
    fut = cli.call_async(req)
    if not spin_until(node, fut.done, 60.0):
        print("no response within 60 s", file=sys.stderr)
        return 1
    print(f"response:\n{fut.result()!r}\n", flush=True)
    return 0


def param(node, a):
    client = AsyncParameterClient(node, a.node)
    if not client.wait_for_services(timeout_sec=10.0):
        print(f"Node not found: {a.node}", file=sys.stderr)
        return 1
    if a.verb == "get":
        fut = client.get_parameters([a.name])
        spin_until(node, fut.done, 10.0)
        v = fut.result().values[0]
        kind = {1: "Boolean", 2: "Integer", 3: "Double", 4: "String"}.get(v.type, f"type {v.type}")
        print(f"{kind} value is: {parameter_value_to_python(v)}")
        return 0
    value = yaml.safe_load(a.value)
    fut = client.set_parameters([Parameter(a.name, value=value)])
    spin_until(node, fut.done, 10.0)
    r = fut.result().results[0]
    if r.successful:
        print("Set parameter successful")
        return 0
    print(f"Setting parameter failed: {r.reason}")
    return 1


def main():
    ap = argparse.ArgumentParser(prog="ros2")
    sub = ap.add_subparsers(dest="cmd", required=True)
    topic = sub.add_parser("topic").add_subparsers(dest="verb", required=True)
    p = topic.add_parser("pub")
    p.add_argument("-r", "--rate", type=float, default=1.0)
    p.add_argument("-1", "--once", action="store_true")
    p.add_argument("-t", "--times", type=int, default=0)
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=1)
    p.add_argument("topic")
    p.add_argument("type")
    p.add_argument("values", nargs="?")
    e = topic.add_parser("echo")
    e.add_argument("--once", action="store_true")
    e.add_argument("--field")
    e.add_argument("topic")
    e.add_argument("type", nargs="?")
    s = sub.add_parser("service").add_subparsers(dest="verb", required=True).add_parser("call")
    s.add_argument("service")
    s.add_argument("type")
    s.add_argument("values", nargs="?")
    prm = sub.add_parser("param").add_subparsers(dest="verb", required=True)
    ps = prm.add_parser("set")
    ps.add_argument("node")
    ps.add_argument("name")
    ps.add_argument("value")
    pg = prm.add_parser("get")
    pg.add_argument("node")
    pg.add_argument("name")
    a = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node("ros2cli_stand_in", start_parameter_services=False)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        if a.cmd == "topic":
            return topic_pub(node, a) if a.verb == "pub" else topic_echo(node, a)
        if a.cmd == "service":
            return service_call(node, a)
        return param(node, a)
    except (KeyboardInterrupt, ExternalShutdownException):
        # Ctrl-C, as ros2cli takes it: rclpy's handler shuts the context down, and a
        # spin that is waiting then raises ExternalShutdownException (seen under load).
        return 0
    except Exception:
        # The same Ctrl-C landing while a spin builds its wait set: rcl refuses the
        # shut-down context with an RCLError ("context is not valid"; under load, 1
        # run in 5). Anything else with the context still up is a real error.
        if not rclpy.ok():
            return 0
        raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
