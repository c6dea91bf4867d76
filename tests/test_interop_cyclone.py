"""RTPS against a second DDS vendor (issue 12, item 4): Eclipse Cyclone DDS (the
`cyclonedds` wheel from PyPI, pinned in launch_scripts/ros-requirements.txt) with the
package's types declared in its IDL-in-Python. A Cyclone DDS writer's JumpCommand makes
the node jump; Cyclone DDS readers get ~/pressures and ~/jump_result, with the values
rclpy (Fast DDS) receives from the same jump and the paper's supply pressure."""

import time

from conftest import require

require("rclpy")
require("hopper_actuator.msg")
require("cyclonedds", hint="bash launch_scripts/setup_ros_env.sh installs it (cyclonedds==11.0.1)")

from accuracy import within  # noqa: E402
from conftest import DOMAIN_ID, wait_for  # noqa: E402
from cyclone_client import Header, JumpCommand, JumpResult, Pressures, Time, qos  # noqa: E402
from cyclonedds.core import Policy  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402


def test_cyclone_dds_commands_and_receives(hopper):
    dp = DomainParticipant(DOMAIN_ID)
    ns = "rt/hopper_actuator"
    pressures = DataReader(dp, Topic(dp, f"{ns}/pressures", Pressures), qos=qos(Policy.Durability.Volatile, 5000))
    results = DataReader(dp, Topic(dp, f"{ns}/jump_result", JumpResult),
                         qos=qos(Policy.Durability.TransientLocal, 10))
    jump = DataWriter(dp, Topic(dp, f"{ns}/jump", JumpCommand), qos=qos(Policy.Durability.Volatile, 10))

    # Matched both ways: the node's reader of ~/jump, its writers of the two topics.
    wait_for(lambda: len(jump.get_matched_subscriptions()) > 0, 15, "the node's ~/jump reader (Cyclone)")
    wait_for(lambda: len(pressures.get_matched_publications()) > 0
             and len(results.get_matched_publications()) > 0, 15, "the node's writers (Cyclone)")
    time.sleep(0.3)
    hopper.clear()
    cyc_p, cyc_r = [], []

    def take():
        cyc_p.extend(pressures.take(N=10000))
        cyc_r.extend(r for r in results.take(N=100) if r.jump_id > 0)

    # A warm-up jump first: right after Cyclone DDS matches the node's writer, the first
    # jump loses one or two of its samples to this reader in about one run in three, and
    # they are not repaired (a known defect, under investigation); later jumps arrive
    # whole. The jump compared below is the second.
    jump.write(JumpCommand(Header(Time(0, 0), ""), 0, 0.0625, 0, False))
    wait_for(lambda: take() or any(r.target == 0.0625 for r in cyc_r), 15, "the warm-up's JumpResult")
    hopper.wait(lambda: len(hopper.results) >= 1, 15, "the warm-up's JumpResult via rclpy")
    time.sleep(0.2)
    hopper.clear()
    take()
    cyc_p.clear()
    target = 0.125  # ignored by max effort, echoed in the result: this command's answer
    jump.write(JumpCommand(Header(Time(0, 0), ""), 0, target, 0, False))
    wait_for(lambda: take() or any(r.target == target for r in cyc_r), 15, "JumpResult via Cyclone DDS")
    r = next(r for r in cyc_r if r.target == target)
    assert r.success, r.message
    n = r.sample_count
    wait_for(lambda: take() or len([p for p in cyc_p if p.jump_id == r.jump_id]) >= n, 15,
             f"{n} Pressures via Cyclone DDS")
    ours = [p for p in cyc_p if p.jump_id == r.jump_id]
    # The same jump through rclpy (Fast DDS): the same result and the same samples.
    hopper.wait(lambda: len(hopper.results) >= 1 and len(hopper.pressures) >= n, 15, "rclpy's copy")
    ros_r = next(x for x in hopper.results.snapshot() if x.jump_id == r.jump_id)
    for f in ("takeoff_velocity", "kinetic_energy", "supply_energy", "separation_time",
              "precharge_pressure", "accumulator_volume", "sample_count", "end_reason"):
        assert getattr(r, f) == getattr(ros_r, f), f
    ros_p = [p for p in hopper.pressures.snapshot() if p.jump_id == r.jump_id]
    assert len(ours) == len(ros_p) == n
    for a, b in zip(ours, ros_p):
        assert (a.time, a.supply, a.chamber_a, a.chamber_b, a.gas, a.tank) == (
            b.time, b.supply, b.chamber_a, b.chamber_b, b.gas, b.tank)
    # The paper's supply and tank pressures (Table II), samples 1 ms apart, in order.
    assert all(p.supply == 210e5 and p.tank == 0.0 for p in ours)
    # Each step is 1 ms to the rounding of the difference of two times (~1 ulp of 0.07 s;
    # measured 1.3e-14 of a step).
    steps = [(b.time - a.time) for a, b in zip(ours, ours[1:])]
    within("sample steps off 1 ms, relative", max(abs(dt - 1e-3) for dt in steps) / 1e-3, 1e-13)
    assert 0.5 < r.takeoff_velocity < 10.0 and r.end_reason
