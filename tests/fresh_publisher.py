"""One fresh rclpy process, as `ros2 topic pub --once` or a user's short script is: it
creates a publisher, waits until a subscriber is matched, publishes one JumpCommand and
either times the answer or exits after a short keep-alive. Started by
tests/first_command.py and tests/test_first_command.py (not collected by pytest).

Both receivers get the same command at once, side by side: hopper_node on `NS/jump`
(answer: the JumpResult whose `target` is the command's) and an rclpy echo node on
/first_command_echo/jump (answer: the echoed command on /first_command_echo/answer).

    python tests/fresh_publisher.py timed  TARGET [NS]  -> prints {"hopper_ms": .., "echo_ms": ..}
    python tests/fresh_publisher.py linger TARGET [NS]  -> publishes, lingers 0.1 s, exits

ROS_DOMAIN_ID comes from the environment."""

import json
import sys
import time
from pathlib import Path

import rclpy
from hopper_actuator.msg import JumpCommand, JumpResult

sys.path.insert(0, str(Path(__file__).resolve().parent))
# The suite's QoS: commands as `ros2 topic pub` sends them (reliable, volatile,
# keep_last 10); answers as ~/jump_result (reliable, transient_local), the echo's too.
from conftest import COMMAND_QOS  # noqa: E402
from conftest import RESULT_QOS as ANSWER_QOS  # noqa: E402

ECHO_IN = "/first_command_echo/jump"
ECHO_OUT = "/first_command_echo/answer"
TIMEOUT = 10.0


def main():
    mode, target = sys.argv[1], float(sys.argv[2])
    ns = sys.argv[3] if len(sys.argv) > 3 else "/hopper_actuator"
    rclpy.init()
    node = rclpy.create_node(f"fresh_publisher_{int(target * 1e6)}")
    to_hopper = node.create_publisher(JumpCommand, f"{ns}/jump", COMMAND_QOS)
    to_echo = node.create_publisher(JumpCommand, ECHO_IN, COMMAND_QOS)
    answered = {}
    sent = [None]

    def on(name):
        def cb(msg):
            if msg.target == target and name not in answered and sent[0] is not None:
                answered[name] = time.monotonic() - sent[0]

        return cb

    if mode == "timed":
        node.create_subscription(JumpResult, f"{ns}/jump_result", on("hopper"), ANSWER_QOS)
        node.create_subscription(JumpCommand, ECHO_OUT, on("echo"), ANSWER_QOS)
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline and not (
        to_hopper.get_subscription_count() > 0 and to_echo.get_subscription_count() > 0
    ):
        rclpy.spin_once(node, timeout_sec=0.005)
    cmd = JumpCommand()
    cmd.mode = JumpCommand.MODE_MAX_EFFORT
    cmd.target = target
    sent[0] = time.monotonic()
    to_hopper.publish(cmd)
    to_echo.publish(cmd)
    if mode == "linger":
        end = time.monotonic() + 0.1
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
    else:
        while time.monotonic() < sent[0] + TIMEOUT and len(answered) < 2:
            rclpy.spin_once(node, timeout_sec=0.01)
        print(json.dumps({f"{k}_ms": (v * 1e3 if (v := answered.get(k)) is not None else None)
                          for k in ("hopper", "echo")}))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
