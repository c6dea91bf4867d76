"""hopper_node over ROS 2, seen from rclpy: results, state streams, QoS, remapping,
parameters, refusals, the optimiser service, pacing and shutdown."""

import math
import signal
import subprocess
import threading
import time

import pytest

pytest.importorskip("rclpy", reason="rclpy missing: source launch_scripts/ros_env.sh")
pytest.importorskip("hopper_actuator.msg", reason="messages missing: source launch_scripts/ros_env.sh")

from conftest import (  # noqa: E402
    DOMAIN_ID,
    NODE_BIN,
    RESULT_QOS,
    Recorder,
    isclose,
    sim_jump,
    wait_for,
)
from hopper_actuator.msg import JumpCommand, JumpResult, PistonState  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

RATE = 1000.0  # state_rate_hz default
SIM_KEYS = [
    "takeoff_velocity",
    "kinetic_energy",
    "supply_energy",
    "energy_residual",
    "work_amplification",
    "separation_time",
    "separation_position",
    "precharge_pressure",
    "accumulator_volume",
]


def stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def check_streams(result, pressures, flows, piston, rate=RATE, volume=40e-6, accumulator=True):
    """Counts, time grid and physics of every sample of one jump."""
    n = math.floor(result.separation_time * rate) + 1
    assert result.sample_count == n
    for stream in (pressures, flows, piston):
        assert len(stream) == n, f"{type(stream[0]).__name__}: {len(stream)} samples, expected {n}"
        for k, m in enumerate(stream):
            assert m.jump_id == result.jump_id
            assert m.header.frame_id
            assert math.isclose(m.time, k / rate, rel_tol=1e-9, abs_tol=1e-12), f"gap at sample {k}: {m.time}"
    for p, f, x in zip(pressures, flows, piston):
        assert p.time == f.time == x.time
        assert 0.0 < p.chamber_a <= p.supply * (1 + 1e-12)
        assert p.chamber_b >= p.tank
        assert math.isclose(f.chamber_a, f.valve + f.accumulator, rel_tol=1e-9, abs_tol=1e-15)
        if accumulator and f.gas_volume < volume * (1 - 1e-9):
            # Accumulator holds oil: gas and chamber A are one pressure.
            assert math.isclose(p.gas, p.chamber_a, rel_tol=1e-9), (p.time, p.gas, p.chamber_a)
        elif accumulator:
            # Full of gas: either empty (no flow) or just starting to take oil at P0.
            assert f.accumulator == 0.0 or (f.accumulator < 0 and math.isclose(p.gas, p.chamber_a, rel_tol=1e-9))
        else:
            assert f.accumulator == 0.0
        assert x.in_contact and x.phase == PistonState.PHASE_STANCE
        assert 0.0 <= x.position <= 0.1 and x.height == x.position
        assert x.valve_opening == 1.0
        assert math.isclose(x.power, x.force * x.velocity, rel_tol=1e-9, abs_tol=1e-9)
    positions = [x.position for x in piston]
    assert positions == sorted(positions)


def check_against_sim(result, *sim_args):
    sim = sim_jump(*sim_args)
    if sim is None:
        pytest.skip("target/release/hopper_sim not built; the core numbers were checked above")
    for key in SIM_KEYS:
        tol = 1e-6 if key == "energy_residual" else 1e-9
        assert isclose(getattr(result, key), sim[key], rel=tol, abs_=1e-12), (key, getattr(result, key), sim[key])
    assert result.end_reason == sim["end_reason"]
    # Peaks also see the node's trace samples, so agree closely, not bit for bit.
    for key in ("peak_power", "peak_chamber_a_pressure", "peak_chamber_b_pressure", "peak_gas_pressure"):
        if key in sim:
            assert isclose(getattr(result, key), sim[key], rel=1e-3), key


def test_default_jump_is_the_papers(hopper):
    result, p, f, x = hopper.jump()
    assert result.success, result.message
    assert result.jump_id == 1
    assert result.end_reason == "separation"
    assert abs(result.takeoff_velocity - 1.152) < 0.002
    assert abs(result.kinetic_energy - 132.7) < 0.2
    assert 1.66 <= result.work_amplification <= 1.70
    assert result.accumulator_enabled
    assert result.precharge_pressure == 92.3e5 and result.accumulator_volume == 40e-6
    assert result.supply_energy > result.kinetic_energy
    assert "1.15" in result.message and "jump 1" in result.message
    check_streams(result, p, f, x)
    check_against_sim(result)

    # jump_id counts up.
    again, *_ = hopper.jump()
    assert again.success and again.jump_id == 2
    assert again.takeoff_velocity == result.takeoff_velocity


def test_no_accumulator(start_node):
    h = start_node("-p", "real_time_factor:=0.0", "-p", "accumulator.enabled:=false")
    result, p, f, x = h.jump()
    assert result.success, result.message
    assert abs(result.takeoff_velocity - 0.887) < 0.002
    assert result.work_amplification == 1.0
    assert not result.accumulator_enabled
    check_streams(result, p, f, x, accumulator=False)
    check_against_sim(result, "--no-accumulator")


def test_namespace_remap_and_params_file(start_node, tmp_path):
    params = tmp_path / "leg.yaml"
    # `/**` so that hopper_sim (which reads /hopper_actuator) takes the same values.
    params.write_text(
        "/**:\n  ros__parameters:\n    load:\n      mass: 150.0\n"
        "    accumulator.precharge_pressure: 80.0e5\n    state_rate_hz: 2000.0\n"
    )
    h = start_node(
        "-r", "__ns:=/left_leg", "-r", "__node:=knee",
        "--params-file", str(params), "-p", "real_time_factor:=0",
        namespace="/left_leg/knee",
    )
    result, p, f, x = h.jump()
    assert result.success, result.message
    assert result.precharge_pressure == 80e5
    assert x[0].header.frame_id == "knee"
    check_streams(result, p, f, x, rate=2000.0)
    check_against_sim(result, "--params-file", str(params))
    # Nothing under the default name.
    names = dict(h.node.get_topic_names_and_types())
    assert "/left_leg/knee/pressures" in names
    assert not any(n.startswith("/hopper_actuator/") for n in names)


def test_plain_topic_remap(start_node):
    h = start_node("-p", "real_time_factor:=0", "-r", "~/jump_result:=/results", result_topic="/results")
    result, *_ = h.jump()
    assert result.success and result.jump_id == 1
    names = dict(h.node.get_topic_names_and_types())
    assert "/results" in names and "/hopper_actuator/pressures" in names
    assert "/hopper_actuator/jump_result" not in names


def test_refusals_leave_the_node_running(start_node):
    # real_time_factor 0.1: the default jump takes ~0.73 s of wall time to publish.
    h = start_node("-p", "real_time_factor:=0.1")
    log_qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=100,
    )
    rosout = Recorder(h.node, Log, "/rosout", log_qos)
    wait_for(lambda: rosout.sub.get_publisher_count() > 0, 10, "/rosout publisher")
    time.sleep(0.3)

    bad = [
        (dict(mode=7), "mode"),
        (dict(target=float("nan")), "finite"),
        (dict(hops=3), "vertical"),  # hopping needs the vertical leg
        (dict(hops=1000), "at most"),
        (dict(mode=JumpCommand.MODE_TARGET_HEIGHT, target=0.1), "vertical"),
        (dict(mode=JumpCommand.MODE_TARGET_VELOCITY, target=5.0), "reachable maximum 1.15"),
        (dict(mode=JumpCommand.MODE_TARGET_VELOCITY, target=-1.0), "> 0"),
    ]
    for i, (cmd, why) in enumerate(bad):
        h.send(**cmd)
        r = h.wait_results(i + 1)[-1]
        assert not r.success and r.jump_id == 0, r
        assert why in r.message, (cmd, r.message)
        assert r.takeoff_velocity == 0.0 and r.end_reason == ""

    # A command while a jump runs.
    h.clear()
    h.send()
    wait_for(lambda: len(h.pressures) > 0, 10, "the first jump to start")
    h.send()
    results = h.wait_results(2, timeout=15)
    refused, done = results[0], results[1]
    assert not refused.success and refused.jump_id == 0 and "running" in refused.message
    assert done.success and done.jump_id == 1
    wait_for(lambda: len(h.pressures) >= done.sample_count, 5, "the first jump's samples")
    assert len(h.pressures) == done.sample_count  # the refusal did not disturb it

    # And a later jump works.
    h.clear()
    h.send()
    later = h.wait_results(1, timeout=15)[0]
    assert later.success and later.jump_id == 2

    warns = [m for m in rosout.snapshot() if m.level == 30 and "refused" in m.msg]
    assert len(warns) >= len(bad) + 1, [m.msg for m in rosout.snapshot()]
    assert all(m.name == "hopper_actuator" for m in warns)
    infos = [m.msg for m in rosout.snapshot() if m.level == 20 and m.msg.startswith("jump ")]
    assert any("jump 1:" in m and "m/s" in m for m in infos)


def test_late_subscriber_gets_last_result(hopper):
    result, *_ = hopper.jump()
    assert result.success
    late = Recorder(hopper.node, JumpResult, "/hopper_actuator/jump_result", RESULT_QOS)
    wait_for(lambda: len(late) >= 1, 10, "the latched JumpResult")
    got = late.snapshot()
    assert len(got) == 1 and got[0].jump_id == 1 and got[0].takeoff_velocity == result.takeoff_velocity


def test_optimizer_service(hopper):
    resp = hopper.call_optimize()
    assert resp.success, resp.message
    assert abs(resp.optimal_precharge - 92.3e5) < 0.5e5
    assert abs(resp.kinetic_energy - 132.7) < 0.2
    assert 1.66 <= resp.work_amplification <= 1.70
    # Not applied: the next jump still uses 92.3 bar.
    r, *_ = hopper.jump()
    assert r.precharge_pressure == 92.3e5


def get_parameter(node, target, name, timeout=5.0):
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, target)
    if not client.wait_for_services(timeout_sec=timeout):
        pytest.xfail(f"parameter services of {target} not available")
    fut = client.get_parameters([name])
    wait_for(fut.done, timeout, f"get_parameters {name}")
    return fut.result().values[0]


def test_optimizer_apply_sets_parameters(hopper):
    resp = hopper.call_optimize(volume=20e-6, apply=True)
    assert resp.success, resp.message
    assert "applied" in resp.message
    assert 1e5 < resp.optimal_precharge < 210e5
    assert abs(resp.optimal_precharge - 92.3e5) > 1e5  # another volume, another optimum
    r, *_ = hopper.jump()
    assert r.success
    assert r.precharge_pressure == resp.optimal_precharge
    assert r.accumulator_volume == 20e-6
    assert isclose(r.kinetic_energy, resp.kinetic_energy, rel=1e-9)

    value = get_parameter(hopper.node, "/hopper_actuator", "accumulator.precharge_pressure")
    assert value.double_value == resp.optimal_precharge
    value = get_parameter(hopper.node, "/hopper_actuator", "accumulator.volume")
    assert value.double_value == 20e-6


def test_optimizer_bad_volume_changes_nothing(hopper):
    for volume in (-1.0, 1.0, float("nan")):  # 1 m^3 is above accumulator.volume's range
        resp = hopper.call_optimize(volume=volume, apply=True)
        assert not resp.success and "volume" in resp.message, resp.message
    r, *_ = hopper.jump()
    assert r.accumulator_volume == 40e-6 and r.precharge_pressure == 92.3e5


def test_pacing_real_time(start_node):
    h = start_node("-p", "real_time_factor:=1.0")
    t0 = time.monotonic()
    result, p, f, x = h.jump()
    wall = time.monotonic() - t0
    assert result.success
    check_streams(result, p, f, x)
    # Publish stamps follow simulated time with no cumulative drift.
    s0 = stamp(p[0])
    lag = [stamp(m) - s0 - m.time for m in p]
    assert max(abs(v) for v in lag) < 0.01, max(lag)
    span = stamp(p[-1]) - s0
    assert 0.070 <= span <= 0.085, span
    assert 0.07 < wall < 1.0, wall
    rx = h.pressures.stamps
    assert 0.05 < rx[-1] - rx[0] < 0.5


def test_sigterm_exits_zero_and_leaves_the_graph(start_node):
    h = start_node("-p", "real_time_factor:=0")
    wait_for(lambda: "hopper_actuator" in h.node.get_node_names(), 5.0, "the node in the ROS graph")
    h.proc.send_signal(signal.SIGTERM)
    h.proc.wait(timeout=10)
    # The node said goodbye (ros_discovery_info): gone from the ROS graph at once.
    # (Fast DDS keeps the DDS endpoint matches until RustDDS's 50 s participant lease
    # runs out: its SPDP dispose is not taken.)
    wait_for(lambda: "hopper_actuator" not in h.node.get_node_names(), 3.0, "the node to leave the graph")
    code, err = h.stop()
    assert code == 0, err
    assert "SIGTERM received" in err


def test_bad_startup_exits_2():
    if not NODE_BIN.exists():
        pytest.skip("hopper_node not built")
    cases = [
        (["--ros-args", "-p", "load.mass:=-1.0"], {}, "load.mass"),
        (["--ros-args", "-p", "accumulator.precharge_pressure:=250e5"], {}, "below supply_pressure"),
        (["--ros-args", "--bogus"], {}, "unknown ROS argument"),
        (["--ros-args", "--params-file", "/no/such.yaml"], {}, "/no/such.yaml"),
        (["stray"], {}, "unexpected argument"),
        ([], {"ROS_DOMAIN_ID": "999"}, "ROS_DOMAIN_ID"),
    ]
    import os

    for args, env, why in cases:
        out = subprocess.run(
            [str(NODE_BIN), *args],
            env={**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID), **env},
            capture_output=True,
            text=True,
            timeout=10,
        )
        assert out.returncode == 2, (args, out.returncode, out.stderr)
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and why in lines[0], (args, out.stderr)


def test_survives_garbage_on_jump_topic(hopper):
    """A JumpCommand that cannot be deserialised is logged and skipped."""
    from rclpy.serialization import serialize_message

    cmd = JumpCommand()
    cmd.header.frame_id = "x" * 40
    raw = serialize_message(cmd)
    # Encapsulation header and part of the string: the string length runs past the end.
    hopper.jump_pub.publish(raw[:20])
    time.sleep(0.3)
    assert hopper.proc.poll() is None
    assert len(hopper.results) == 0  # skipped, not answered
    r, *_ = hopper.jump()
    assert r.success and r.jump_id == 1


def test_log_level(start_node):
    h = start_node("-p", "real_time_factor:=0", "--log-level", "debug")
    assert h.jump()[0].success
    code, err = h.stop()
    assert code == 0
    assert "[DEBUG]" in err and "jump command" in err
    assert "[INFO]" in err and "started on ROS_DOMAIN_ID" in err

    h = start_node("-p", "real_time_factor:=0", "--log-level", "hopper_actuator:=warn")
    h.send(mode=9)
    assert not h.wait_results(1)[0].success
    code, err = h.stop()
    assert code == 0
    assert "[INFO]" not in err and "[DEBUG]" not in err
    assert "[WARN]" in err and "unknown mode 9" in err
