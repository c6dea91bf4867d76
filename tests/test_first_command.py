"""The first command of a fresh process (issue 12, item 1): fresh rclpy processes
(tests/fresh_publisher.py) publish one JumpCommand, as `ros2 topic pub --once` does, to
the node and, side by side, to an rclpy echo node. Before the fix in the vendored RustDDS
(early samples held until discovery matches their writer, vendor/rustdds/PATCHED.md)
one first command in ~8 was answered after Fast DDS's 3 s heartbeat period, and a
publisher that exits 0.1 s after publishing was sometimes not heard at all."""

from conftest import require

require("rclpy")
require("hopper_actuator.msg")

import first_command  # noqa: E402

RUNS = 8


def test_fresh_publishers_are_answered_at_once(start_node):
    h = start_node("-p", "real_time_factor:=0.0")
    echo = first_command.Echo(h.ros)
    try:
        timed, linger, got_hopper, got_echo = first_command.run({"node": h}, echo, RUNS)["node"]
    finally:
        echo.close()
    report = first_command.summary(timed, linger, got_hopper, got_echo)
    hopper_ms = [t[0] for t in timed]
    # No answer lost and none multi-second (the bug's 3 s); typical is 3-25 ms on this
    # machine, so 1 s is a generous bound for a loaded CI machine.
    assert all(ms is not None and ms < 1000.0 for ms in hopper_ms), report
    # A publisher that lingers 0.1 s is heard at least as often as by rclpy itself.
    assert len(got_hopper) >= len(got_echo), report
    assert len(got_hopper) >= RUNS - 1, report
    print(report)
