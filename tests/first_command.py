"""The first command of a fresh process, hopper_node against an rclpy receiver, side by
side in one run (issue 12, item 1). Not collected by pytest. Run after `cargo build
--release` and `source launch_scripts/ros_env.sh`:

    python tests/first_command.py [--runs 50]

1. timed: N fresh processes (tests/fresh_publisher.py) each publish one JumpCommand to
   hopper_node and, at the same moment, to an rclpy echo node, and time both answers
   (hopper: its JumpResult; echo: the command sent back).
2. linger: N fresh processes publish once and exit after a 0.1 s keep-alive (the
   `ros2 topic pub --once` pattern); counted: commands hopper_node answered vs. commands
   the echo node received.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import conftest  # noqa: E402
import fresh_publisher as fp  # noqa: E402

SCRIPT = HERE / "fresh_publisher.py"


class Echo:
    """An rclpy receiver: sends every command back on fp.ECHO_OUT, and counts them."""

    def __init__(self, ros):
        from hopper_actuator.msg import JumpCommand

        self.ros = ros
        self.node = ros.new_node("first_command_echo")
        self.lock = threading.Lock()
        self.targets = []
        self.out = self.node.create_publisher(JumpCommand, fp.ECHO_OUT, fp.ANSWER_QOS)
        self.sub = self.node.create_subscription(JumpCommand, fp.ECHO_IN, self._cb, fp.COMMAND_QOS)

    def _cb(self, msg):
        with self.lock:
            self.targets.append(msg.target)
        self.out.publish(msg)

    def seen(self):
        with self.lock:
            return set(self.targets)

    def close(self):
        self.ros.remove_node(self.node)


def fresh(mode, target, ns="/hopper_actuator", timeout=30):
    env = dict(os.environ, ROS_DOMAIN_ID=str(conftest.DOMAIN_ID))
    out = subprocess.run([sys.executable, str(SCRIPT), mode, repr(target), ns], env=env,
                         capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1]) if mode == "timed" else None


def run(hoppers, echo, runs, first_target=1.0):
    """Per hopper_node of `hoppers` ({label: HopperNode}, interleaved so that they share
    the machine's load): (timed answers [(hopper_ms, echo_ms)], linger targets sent,
    answered by that node, received by echo). Each command has its own `target`
    (max-effort ignores it, the JumpResult echoes it), so an answer cannot be confused
    with an earlier one."""
    out = {label: ([], [], set(), set()) for label in hoppers}
    target = first_target
    for _ in range(runs):
        for label, h in hoppers.items():
            target += 1e-3
            r = fresh("timed", target, h.ns)
            out[label][0].append((r["hopper_ms"], r["echo_ms"]))
            # The next process starts after this jump's result: one command at a time.
            h.wait(lambda t=target: any(m.target == t for m in h.results.snapshot()), 15,
                   "the timed command's result")
    for _ in range(runs):
        for label, h in hoppers.items():
            target += 1e-3
            out[label][1].append(target)
            fresh("linger", target, h.ns)
            time.sleep(0.3)  # let a lost or late one show up before the next process
    time.sleep(1.0)
    seen = echo.seen()
    for label, h in hoppers.items():
        timed, linger, got_h, got_e = out[label]
        got_h |= {m.target for m in h.results.snapshot()} & set(linger)
        got_e |= seen & set(linger)
    return out


def summary(timed, linger, got_hopper, got_echo):
    lines = []
    for i, name in enumerate(("hopper_node", "rclpy echo")):
        v = [t[i] for t in timed]
        ok = sorted(x for x in v if x is not None)
        late = sum(1 for x in v if x is None or x > 100)
        lines.append(
            f"timed  {name:12s}: {len(ok)}/{len(v)} answered, median {statistics.median(ok):.1f} ms, "
            f"max {max(ok):.1f} ms, > 100 ms or lost: {late}"
        )
    lines.append(f"linger hopper_node  : {len(got_hopper)}/{len(linger)} commands answered")
    lines.append(f"linger rclpy echo   : {len(got_echo)}/{len(linger)} commands received")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--before", help="a second hopper_node binary (e.g. main's), run side by side, interleaved")
    args = ap.parse_args()
    ros = conftest.Ros(single_threaded=True)
    hoppers = {}
    echo = None
    try:
        hoppers["this build"] = conftest.HopperNode(ros, ["-p", "real_time_factor:=0.0"])
        if args.before:
            hoppers["before"] = conftest.HopperNode(
                ros, ["-p", "real_time_factor:=0.0", "-r", "__ns:=/before"],
                namespace="/before/hopper_actuator", binary=args.before)
        echo = Echo(ros)
        print(f"ROS_DOMAIN_ID {conftest.DOMAIN_ID}, {args.runs} fresh processes per mode and node: "
              + ", ".join(f"{k} = {h.binary}" for k, h in hoppers.items()))
        res = run(hoppers, echo, args.runs)
        for label, r in res.items():
            print(f"--- {label}")
            print("timed answers (hopper_ms, echo_ms):", [(round(a or -1, 1), round(b or -1, 1)) for a, b in r[0]])
            print(summary(*r))
    finally:
        if echo is not None:
            echo.close()
        for h in hoppers.values():
            h.stop()
        ros.shutdown()


if __name__ == "__main__":
    main()
