"""hopper_node over ROS 2, seen from rclpy: results, state streams, QoS, remapping,
parameters, refusals, the optimiser service, pacing and shutdown."""

import math
import os
import signal
import statistics
import subprocess
import time

import pytest
from conftest import require

# Not pytest.importorskip: under HOPPER_REQUIRE_ROS a missing module fails the run.
require("rclpy")
require("hopper_actuator.msg")

from accuracy import close, plausible, within  # noqa: E402
from conftest import (  # noqa: E402
    DOMAIN_ID,
    RESULT_QOS,
    Recorder,
    node_binary,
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

# The paper's Table II (params/default.yaml): what the per-sample physics is checked with.
PAPER = dict(
    supply=210e5,  # p_s (Pa)
    tank=0.0,  # p_t (Pa)
    rated_flow=5e-4,  # q_n: 30 L/min (m^3/s)
    rated_drop=210e5,  # p_n (Pa)
    piston_d=0.025,  # m
    rod_d=0.016,  # m
    mass=200.0,  # kg
    friction=1000.0,  # B (N s/m)
    precharge=92.3e5,  # P0 (Pa)
    volume=40e-6,  # V0 (m^3)
    polytropic=1.4,  # n
)
A_P = math.pi / 4 * PAPER["piston_d"] ** 2
ALPHA = (PAPER["piston_d"] ** 2 - PAPER["rod_d"] ** 2) / PAPER["piston_d"] ** 2

# Largest errors allowed in check_streams for the default jump (40 mL, 92.3 bar, 1 kHz),
# about 10x the largest measured (in the comments; 0 = bit-equal: the node evaluates the
# same expression, and 1e-15, 4.5 ulp, leaves room for the arithmetic to be reordered).
# Relative: to the expected value (with a floor far below its scale), and for the two
# integrals to one sample's largest step (v_max/rate, a_max/rate).
STREAM_TOL = {
    "time": 2e-15,  # sample k at k/rate, relative to 1/rate; measured 2.0e-16
    "q_sum": 1e-14,  # by construction: q_a = q_v + q_c; measured 1.7e-15 (1.2e-15 at 2 kHz)
    "power": 1e-15,  # by construction: P = F*v; measured 0
    "force": 3e-15,  # F vs p_a*A_p - p_b*alpha*A_p; measured 2.5e-16 (3.6e-16 at 2 kHz)
    "valve": 2e-15,  # q_v vs q_n*sqrt((p_s - p_a)/p_n); measured 1.6e-16
    "chamber_b": 3e-15,  # q_b vs q_n*sqrt((p_b - p_t)/p_n); measured 2.3e-16
    "q_a": 1e-15,  # q_a vs A_p*v (incompressible oil); measured 0
    "q_b": 1e-15,  # q_b vs alpha*A_p*v; measured 0
    # P_gas vs P0*(V0/V_gas)^n while holding oil (eq. 9). The model computes it as
    # P0*exp(n*(ln V0 - ln V_gas)) (no division on its critical path): the two logarithms'
    # rounding (~1 ulp of ln V ~ -10, 1.8e-15 each) times n; measured 1.5e-15 (0 before).
    "gas": 6e-15,
    "acceleration": 1e-15,  # a vs (F - B*v)/m; measured 2.2e-16
    "position": 5e-8,  # x step vs the corrected trapezoid of v and a; measured 6.7e-9
    "velocity": 5e-4,  # v step vs the trapezoid of a; measured 7.4e-5
}
# The integrals' errors depend on the motion (largest at the first step, where the
# acceleration jumps from its start value): per jump, also ~10x the measured. Without
# accumulator chamber A runs at the valve's edge: q_v measured 3.6e-15.
NO_ACCUMULATOR_TOL = dict(STREAM_TOL, valve=4e-14, position=5e-7, velocity=5e-3)  # measured 5.7e-8, 5.1e-4
RATE_2KHZ_TOL = dict(STREAM_TOL, position=7e-8, velocity=2e-4)  # 150 kg, 80 bar; measured 7.5e-9, 2.3e-5


def stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def rel_err(got, want, floor=0.0):
    return abs(got - want) / max(abs(want), floor) if (want or floor) else abs(got)


def check_streams(result, pressures, flows, piston, rate=RATE, leg=PAPER, accumulator=True, tol=STREAM_TOL):
    """Counts, time grid and physics of every sample of one jump: the message fields
    against the paper's equations (eq. 4, 5, 9, Newton with viscous friction) and against
    each other across the three streams and successive samples. Returns the largest
    error of each check (the figures STREAM_TOL is set from; HOPPER_PRINT_ERRORS=1 prints
    them)."""
    worst = {}  # key -> (largest error, where)

    def record(key, e, where):
        old = worst.get(key)
        if old is None or not (e <= old[0] or math.isnan(old[0])):  # a NaN is kept, and fails
            worst[key] = (e, where)

    n = math.floor(result.separation_time * rate) + 1
    assert result.sample_count == n
    for stream in (pressures, flows, piston):
        assert len(stream) == n, f"{type(stream[0]).__name__}: {len(stream)} samples, expected {n}"
        for k, m in enumerate(stream):
            assert m.jump_id == result.jump_id
            assert m.header.frame_id
            record("time", rel_err(m.time, k / rate, floor=1 / rate), f"gap at sample {k}: {m.time}")
    assert result.separation_time - piston[-1].time < 1 / rate  # the last sample before separation
    assert piston[-1].position <= result.separation_position

    qn, pn = leg["rated_flow"], leg["rated_drop"]
    p0, v0, ng = leg["precharge"], leg["volume"], leg["polytropic"]
    gas_volume_max = 0.0
    for p, f, x in zip(pressures, flows, piston):
        assert p.time == f.time == x.time
        assert p.supply == leg["supply"] and p.tank == leg["tank"]
        assert p.chamber_a > 0.0
        assert p.chamber_b >= p.tank
        assert x.in_contact and x.phase == PistonState.PHASE_STANCE
        assert 0.0 <= x.position <= 0.1
        assert x.velocity >= 0.0
        assert x.valve_opening == 1.0  # the max-effort jump: the valve fully open
        # Invariants that hold by construction of the messages (the node fills these
        # fields from one another), kept to catch a field filled from the wrong value:
        # q_a = q_v + q_c (eq. 7), P = F*v, height = x on the horizontal leg.
        record("q_sum", rel_err(f.chamber_a, f.valve + f.accumulator, floor=1e-6 * qn), x.time)
        record("power", rel_err(x.power, x.force * x.velocity, floor=1e-3 * p.supply * A_P), x.time)
        assert x.height == x.position

        # Checks that can fail: each field against the equations of the others.
        where = (x.time, p.chamber_a, p.chamber_b, p.gas, f.gas_volume, x.velocity)
        force = p.chamber_a * A_P - p.chamber_b * ALPHA * A_P
        record("force", rel_err(x.force, force, floor=1e-3 * p.supply * A_P), where)
        # Valve metering edges, u = 1: eq. 4 (P -> A) and eq. 5 (B -> T).
        q_v = qn * math.sqrt((p.supply - p.chamber_a) / pn)
        record("valve", rel_err(f.valve, q_v, floor=1e-6 * qn), where)
        q_b = qn * math.sqrt((p.chamber_b - p.tank) / pn)
        record("chamber_b", rel_err(f.chamber_b, q_b, floor=1e-6 * qn), where)
        # Incompressible oil: the chambers' flows are the piston's swept volume rates.
        record("q_a", rel_err(f.chamber_a, A_P * x.velocity, floor=1e-6 * qn), where)
        record("q_b", rel_err(f.chamber_b, ALPHA * A_P * x.velocity, floor=1e-6 * qn), where)
        # Newton: m*a = F - B*v (horizontal leg, the load still pushed).
        a = (x.force - leg["friction"] * x.velocity) / leg["mass"]
        record("acceleration", rel_err(x.acceleration, a, floor=1e-3 * p.supply * A_P / leg["mass"]), where)

        if not accumulator:
            assert f.accumulator == 0.0 and f.gas_volume == 0.0
        elif f.gas_volume < v0 * (1 - 1e-9):
            # Holding oil: the gas follows the polytrope P0*(V0/V_gas)^n (eq. 9), and
            # chamber A is at the gas pressure (equal by construction of the model).
            record("gas", rel_err(p.gas, p0 * (v0 / f.gas_volume) ** ng), where)
            assert p.gas == p.chamber_a, where
        else:
            # Full of gas (V_gas = V0, P_gas = P0 exactly): empty (no flow), or just starting
            # to take oil as chamber A reaches P0, where the model sets it to exactly P0
            # (both measured difference 0; were rel 1e-12 and 1e-9).
            assert p.gas == p0, where
            gas_volume_max = max(gas_volume_max, f.gas_volume)
            assert f.accumulator <= 0.0, where
            if f.accumulator < 0:
                assert p.chamber_a == p0, where

    # Successive samples: x is the integral of v and v the integral of a, at the sample
    # rate. x: the trapezoid rule with its end correction (dt^2/12*(a1 - a2), exact for a
    # cubic x(t)); v: the trapezoid rule. Errors relative to one sample's largest step.
    dt = 1 / rate
    v_max = max(x.velocity for x in piston)
    a_max = max(abs(x.acceleration) for x in piston)
    for x1, x2 in zip(piston, piston[1:]):
        where = (x1.time, x1.position, x1.velocity, x1.acceleration)
        step = (x1.velocity + x2.velocity) / 2 * dt + (x1.acceleration - x2.acceleration) * dt**2 / 12
        record("position", abs((x2.position - x1.position) - step) / (v_max * dt), where)
        step = (x1.acceleration + x2.acceleration) / 2 * dt
        record("velocity", abs((x2.velocity - x1.velocity) - step) / (a_max * dt), where)
    positions = [x.position for x in piston]
    assert positions == sorted(positions)
    # Physical limits (with a rounding allowance): chamber A at most the supply, the gas
    # volume at most V0.
    plausible("chamber A pressure over the supply, highest", max(p.chamber_a for p in pressures) / leg["supply"],
              0.0, 1 + 1e-12)
    plausible("gas volume over V0 while full, largest", gas_volume_max / v0, 0.0, 1 + 1e-12)
    # The largest error of each check against its bound (the accumulator's only where
    # there is one).
    assert set(worst) == set(tol) - ({"gas"} if not accumulator else set()), sorted(worst)
    for key, (e, where) in worst.items():
        try:
            within(f"stream {key}", e, tol[key])
        except AssertionError as failed:
            raise AssertionError(f"{failed}; the largest at {where}") from None
    err = {k: e for k, (e, _) in worst.items()}
    if os.environ.get("HOPPER_PRINT_ERRORS"):
        print("stream errors", rate, {k: f"{v:.2g}" for k, v in err.items()})
    return err


def check_against_sim(result, *sim_args):
    """The node's JumpResult against `hopper_sim jump --json` with the same settings: the
    same core, so the same numbers bit for bit (measured: every difference 0, peaks
    included; before, rel 1e-9, 1e-6 for energy_residual, 1e-3 for the peaks)."""
    sim = sim_jump(*sim_args)  # fails if hopper_sim is not built
    for key in SIM_KEYS + ["peak_power", "peak_chamber_a_pressure", "peak_chamber_b_pressure", "peak_gas_pressure"]:
        assert key in sim, key
        assert getattr(result, key) == sim[key], (key, getattr(result, key), sim[key])
    assert result.end_reason == sim["end_reason"]


def test_default_jump_is_the_papers(hopper):
    result, p, f, x = hopper.jump()
    assert result.success, result.message
    assert result.jump_id == 1
    assert result.end_reason == "separation"
    # The paper's model figures (README table), to ~10x the rounding of the paper's digits
    # off what the node gets: 1.15177 m/s (2.3e-4 off), 132.658 J (0.042), 1.68685 (8.5e-4).
    close("takeoff velocity vs the paper's 1.152 m/s", result.takeoff_velocity, 1.152, 0.002 / 1.152)
    close("kinetic energy vs the paper's 132.7 J", result.kinetic_energy, 132.7, 0.2 / 132.7)
    close("amplification vs the paper's 1.686", result.work_amplification, 1.686, 0.005 / 1.686)  # was 1.66..1.70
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
    # The paper's 0.887; 0.88681 here (1.9e-4 off).
    close("takeoff velocity vs the paper's 0.887 m/s", result.takeoff_velocity, 0.887, 0.002 / 0.887)
    assert result.work_amplification == 1.0
    assert not result.accumulator_enabled
    check_streams(result, p, f, x, accumulator=False, tol=NO_ACCUMULATOR_TOL)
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
    check_streams(result, p, f, x, rate=2000.0, leg=dict(PAPER, mass=150.0, precharge=80e5), tol=RATE_2KHZ_TOL)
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
    assert not refused.success and refused.jump_id == 0 and "running" in refused.message, refused.message
    assert done.success and done.jump_id == 1, (done.message, refused.message, h.output()[-3000:])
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
    # The paper's 92.3 bar / 132.7 J / 1.686; measured 92.392 bar (9.2e3 Pa off), 132.658 J,
    # 1.68685. hopper_sim optimize --volume 40mL gives 92.39 bar: that to 10x its 242 Pa.
    close("optimal precharge vs the paper's 92.3 bar", resp.optimal_precharge, 92.3e5, 0.5e5 / 92.3e5)
    close("optimal precharge vs hopper_sim's 92.39 bar", resp.optimal_precharge, 92.39e5, 2.5e3 / 92.39e5)
    close("kinetic energy vs the paper's 132.7 J", resp.kinetic_energy, 132.7, 0.2 / 132.7)
    close("amplification vs the paper's 1.686", resp.work_amplification, 1.686, 0.005 / 1.686)  # was 1.66..1.70
    # Not applied: the next jump still uses 92.3 bar.
    r, *_ = hopper.jump()
    assert r.precharge_pressure == 92.3e5


# The node's six parameter services must be discoverable within this many seconds of
# the node's topics and ~/optimize_precharge (conftest's wait_ready): they are created with
# them. (This was a pytest.xfail after 5 s: the regression went unnoticed as an "xfail".)
# Measured: 3.4e-5 s (they are already there when wait_ready returns); the bound is a
# liveness bound, with room for a loaded 2-core CI machine.
PARAM_SERVICES_BOUND = 2.0


def parameter_client(node, target, bound=PARAM_SERVICES_BOUND):
    """An AsyncParameterClient whose services are ready; fails if they do not appear within
    `bound` s (they once did not: the regression the README names)."""
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, target)
    t0 = time.monotonic()
    ok = client.wait_for_services(timeout_sec=bound)
    took = time.monotonic() - t0
    assert ok, f"parameter services of {target} did not appear within {bound} s"
    return client, took


def get_parameter(node, target, name, timeout=5.0):
    client, _ = parameter_client(node, target)
    fut = client.get_parameters([name])
    wait_for(fut.done, timeout, f"get_parameters {name}")
    return fut.result().values[0]


def test_parameter_services_appear_within_bound(start_node):
    """Every parameter service of a freshly started node, for a fresh client, within
    PARAM_SERVICES_BOUND of the node being discovered; and each of them answers."""
    from rcl_interfaces.msg import ParameterType

    h = start_node("-p", "real_time_factor:=0")
    client, took = parameter_client(h.node, "/hopper_actuator")
    if os.environ.get("HOPPER_PRINT_ERRORS"):
        print("param services took", took)
    plausible("parameter services discovered after the node (s)", took, 0.0, PARAM_SERVICES_BOUND)
    services = dict(h.node.get_service_names_and_types_by_node("hopper_actuator", "/"))
    for srv in ("list_parameters", "describe_parameters", "get_parameters", "get_parameter_types",
                "set_parameters", "set_parameters_atomically"):
        assert f"/hopper_actuator/{srv}" in services, (srv, sorted(services))
    fut = client.get_parameters(["load.mass"])
    wait_for(fut.done, 5.0, "get_parameters reply")
    (v,) = fut.result().values
    assert v.type == ParameterType.PARAMETER_DOUBLE and v.double_value == 200.0


def test_optimizer_apply_sets_parameters(hopper):
    resp = hopper.call_optimize(volume=20e-6, apply=True)
    assert resp.success, resp.message
    assert "applied" in resp.message
    assert 1e5 < resp.optimal_precharge < 210e5  # plausibility (wide): inside the search range
    # Another volume, another optimum (86.0 bar).
    plausible("optimum moved from 92.3 bar (Pa)", abs(resp.optimal_precharge - 92.3e5), 1e5, float("inf"))
    r, *_ = hopper.jump()
    assert r.success
    assert r.precharge_pressure == resp.optimal_precharge
    assert r.accumulator_volume == 20e-6
    # The service evaluated the same jump: the same number (measured difference 0; was rel 1e-9).
    assert r.kinetic_energy == resp.kinetic_energy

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
    # Publish stamps follow simulated time with no cumulative drift: the lag of the last ten
    # samples is that of the first ten (medians, so one late wake-up does not count).
    # The lower bounds are the pacing itself (never ahead of simulated time). The upper
    # ones only catch a stall or free-running: 10x over what a loaded machine shows
    # (measured lag 2.4-4.8 ms idle, one sample at 10.9 ms with both cores busy; span
    # 73.2-74.4 ms for the 73 ms of samples). The figures: tests/bench_timing.py.
    s0 = stamp(p[0])
    lag = [stamp(m) - s0 - m.time for m in p]
    drift = statistics.median(lag[-10:]) - statistics.median(lag[:10])
    plausible("pacing: drift of the publish lag (s)", abs(drift), 0.0, 0.05)
    plausible("pacing: largest publish lag (s)", max(abs(v) for v in lag), 0.0, 0.2)
    plausible("pacing: span of the stamps (s)", stamp(p[-1]) - s0, 0.070, 0.073 + 0.2)
    plausible("pacing: wall time of the jump (s)", wall, 0.07, 5.0)
    rx = h.pressures.stamps
    plausible("pacing: span of the receive times (s)", rx[-1] - rx[0], 0.05, 2.0)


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
    node_bin = node_binary()  # missing: a failure under HOPPER_REQUIRE_ROS
    cases = [
        (["--ros-args", "-p", "load.mass:=-1.0"], {}, "load.mass"),
        (["--ros-args", "-p", "accumulator.precharge_pressure:=250e5"], {}, "below supply_pressure"),
        (["--ros-args", "--bogus"], {}, "unknown ROS argument"),
        (["--ros-args", "--params-file", "/no/such.yaml"], {}, "/no/such.yaml"),
        (["stray"], {}, "unexpected argument"),
        ([], {"ROS_DOMAIN_ID": "999"}, "ROS_DOMAIN_ID"),
    ]
    for args, env, why in cases:
        out = subprocess.run(
            [str(node_bin), *args],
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


# ---------------------------------------------------------------- conftest's HOPPER_REQUIRE_ROS hooks
# A child pytest (pytester, in a subprocess) with a copy of tests/conftest.py (and the
# accuracy.py it imports) and small modules that skip, xfail and miss imports in each way the suite could.

CHILD_MODULES = {
    "test_runtime": """
        import pytest

        def test_passes():
            pass

        def test_skips():
            pytest.skip("no frobnicator")

        @pytest.mark.xfail(reason="known to break")
        def test_xfails():
            assert False

        @pytest.mark.xfail(reason="thought to break")
        def test_xpasses():
            pass
    """,
    "test_importorskip": """
        import pytest
        pytest.importorskip("hopper_no_such_module")

        def test_never_collected():
            pass
    """,
    "test_require": """
        from conftest import require
        require("json")  # HOPPER_TEST_HIDE_MODULES=json: as if it were not installed

        def test_never_collected():
            pass
    """,
    # Like tests/reference/: a subdirectory is held to the same rules.
    "sub/test_elsewhere": """
        import pytest

        def test_skips_elsewhere():
            pytest.skip("in a subdirectory")
    """,
}


def child_pytest(pytester, monkeypatch, required, conftest_extra="", args=()):
    import textwrap

    from conftest import HERE

    monkeypatch.setenv("HOPPER_TEST_HIDE_MODULES", "json")
    if required:
        monkeypatch.setenv("HOPPER_REQUIRE_ROS", "1")
    else:
        monkeypatch.delenv("HOPPER_REQUIRE_ROS", raising=False)
    pytester.makeconftest((HERE / "conftest.py").read_text() + textwrap.dedent(conftest_extra))
    (pytester.path / "accuracy.py").write_text((HERE / "accuracy.py").read_text())  # conftest imports it
    for name, source in CHILD_MODULES.items():
        path = pytester.path / f"{name}.py"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(source))
    return pytester.runpytest_subprocess("--continue-on-collection-errors", "-p", "no:cacheprovider", *args)


def test_hooks_fail_every_skip_xfail_and_missing_import_when_required(pytester, monkeypatch):
    res = child_pytest(pytester, monkeypatch, required=True)
    out = res.stdout.str()
    # skip, xfail and xpass fail, in a subdirectory too; importorskip and require() are
    # collection errors.
    res.assert_outcomes(passed=1, failed=4, errors=2)
    assert res.ret != 0
    assert "this test was skipped (call): no frobnicator" in out
    assert "this test was xfailed (call): known to break" in out
    assert "this test was xpassed (call): thought to break" in out
    assert "this test was skipped (call): in a subdirectory" in out
    assert "test_importorskip.py was skipped at collection" in out and "hopper_no_such_module" in out
    assert "json missing" in out and "a missing dependency fails the run" in out
    assert "HOPPER_REQUIRE_ROS: skipped or xfailed, counted as failures" in out


def test_hooks_let_a_developer_skip_with_the_reason(pytester, monkeypatch):
    res = child_pytest(pytester, monkeypatch, required=False)
    res.assert_outcomes(passed=1, skipped=4, xfailed=1, xpassed=1)
    assert res.ret == 0
    out = res.stdout.str()
    assert "no frobnicator" in out and "hopper_no_such_module" in out and "json missing" in out


def test_sessionfinish_fails_a_skip_that_got_past_the_report_hooks(pytester, monkeypatch):
    # An outer wrapper that turns a pass into a skip after conftest's wrapper has looked:
    # only pytest_runtest_logreport + pytest_sessionfinish can catch that one.
    late = """
        @pytest.hookimpl(wrapper=True, tryfirst=True)
        def pytest_runtest_makereport(item, call):
            rep = yield
            if item.name == "test_passes" and rep.when == "call":
                rep.outcome, rep.longrepr = "skipped", (str(item.path), 1, "Skipped: made late")
            return rep
    """
    res = child_pytest(pytester, monkeypatch, required=True, conftest_extra=late, args=["test_runtime.py::test_passes"])
    res.assert_outcomes(skipped=1)  # nothing failed: the exit status comes from sessionfinish
    assert res.ret == pytest.ExitCode.TESTS_FAILED
    assert "test_runtime.py::test_passes: skipped/xfailed: made late" in res.stdout.str()
