"""The live node (control.source external) seen from rclpy: a controller closes the loop
through ~/piston_state and ~/valve_command, free-running and in lock-step (/clock),
with the watchdog, refusals of bad openings and ~/reset."""

import os
import subprocess
import sys
import threading
import time

import pytest
from conftest import require

require("rclpy")
require("hopper_actuator.msg")
require("std_srvs.srv")
require("rosgraph_msgs.msg")

from accuracy import close, plausible, within  # noqa: E402
from conftest import (  # noqa: E402
    COMMAND_QOS,
    DOMAIN_ID,
    REPO,
    RESULT_QOS,
    STATE_QOS,
    Recorder,
    sim_jump,
    wait_for,
)
from hopper_actuator.msg import PistonState, ValveCommand  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

EXTERNAL = ("-p", "control.source:=external")
VERTICAL = ("-p", "leg.orientation:=vertical")
LOCKSTEP = ("-p", "control.lockstep:=true")
LOG_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
)


class Loop:
    """An in-process controller: one ValveCommand per PistonState, stamped with the
    state's stamp (the state it answers)."""

    def __init__(self, h, law):
        self.law = law
        self.lock = threading.Lock()
        self.states = []
        self.pub = h.node.create_publisher(ValveCommand, f"{h.ns}/valve_command", COMMAND_QOS)
        self.sub = h.node.create_subscription(PistonState, f"{h.ns}/piston_state", self.on_state, STATE_QOS)
        wait_for(lambda: self.pub.get_subscription_count() > 0, 10, "~/valve_command subscriber")

    def on_state(self, s):
        cmd = ValveCommand()
        cmd.header.stamp = s.header.stamp
        cmd.opening = float(self.law(s))
        self.pub.publish(cmd)
        with self.lock:
            self.states.append(s)

    def snapshot(self):
        with self.lock:
            return list(self.states)


def paper_jump():
    separated = [False]

    def law(s):
        if not s.in_contact and s.time > 0.0:
            separated[0] = True
        return 0.0 if separated[0] else 1.0

    return law


def pd(target=0.05, kp=20.0, kd=0.5):
    return lambda s: max(-1.0, min(1.0, kp * (target - s.position) - kd * s.velocity))


def set_params(h, **values):
    client = AsyncParameterClient(h.node, h.ns)
    assert client.wait_for_services(timeout_sec=10)
    params = [Parameter(k.replace("__", "."), value=v) for k, v in values.items()]
    fut = client.set_parameters(params)
    wait_for(fut.done, 10, "set_parameters")
    return fut.result().results


def reset(h):
    cli = h.node.create_client(Trigger, f"{h.ns}/reset")
    assert cli.wait_for_service(timeout_sec=10)
    fut = cli.call_async(Trigger.Request())
    wait_for(fut.done, 10, "~/reset response")
    h.node.destroy_client(cli)
    return fut.result()


def rosout(h):
    r = Recorder(h.node, Log, "/rosout", LOG_QOS)
    wait_for(lambda: r.sub.get_publisher_count() > 0, 10, "/rosout publisher")
    time.sleep(0.3)
    return r


def live_results(h, n=1, timeout=20.0):
    def got():
        return [r for r in h.results.snapshot() if r.success and r.hop >= 1 and r.hops == 0]

    h.wait(lambda: len(got()) >= n, timeout, f"{n} live JumpResult(s)")
    return got()


def test_lockstep_full_open_equals_the_internal_jump(start_node):
    # Started internal with lock-step set: the jump first, then the same node external.
    h = start_node(*LOCKSTEP, "-p", "real_time_factor:=0.0")
    internal, *_ = h.jump()
    assert internal.success, internal.message
    # No live run yet: /clock has a publisher but no ticks, jumps run as before.
    assert all(r.successful for r in set_params(h, control__source="external"))
    h.clear()
    loop = Loop(h, paper_jump())
    resp = reset(h)
    assert resp.success, resp.message
    assert "lock-step" in resp.message
    (live,) = live_results(h)[:1]
    # The same engine stepped at 1 ms with u = 1: DOP853 stops at each period, so the jump
    # moves at the level of its rtol 1e-10. Measured 2.5e-11 (velocity), 3.5e-11 (time),
    # 5.0e-11 (kinetic energy, amplification), 3.9e-11 (supply energy), 5.5e-12 (peak p_a).
    close("takeoff velocity vs the internal jump", live.takeoff_velocity, internal.takeoff_velocity, 3e-10)
    close("separation time vs the internal jump", live.separation_time, internal.separation_time, 4e-10)
    close("kinetic energy vs the internal jump", live.kinetic_energy, internal.kinetic_energy, 5e-10)
    close("supply energy vs the internal jump", live.supply_energy, internal.supply_energy, 4e-10)
    close("amplification vs the internal jump", live.work_amplification, internal.work_amplification, 5e-10)
    close("peak chamber A pressure vs the internal jump", live.peak_chamber_a_pressure,
          internal.peak_chamber_a_pressure, 6e-11)
    assert live.end_reason == internal.end_reason == "separation"
    # Lock-step stamps are simulated time.
    s = loop.snapshot()[5]
    assert s.header.stamp.sec * 1e9 + s.header.stamp.nanosec == round(s.time * 1e9)
    # A jump command meanwhile is refused with the reason.
    h.clear()
    h.send()
    refusal = h.wait_results(1)[-1]
    assert not refusal.success and "control.source is external" in refusal.message


def test_lockstep_full_open_on_the_compressible_model(start_node):
    # With a fidelity.* effect the live run is the compressible leg (RODAS3): the same
    # node's internal jump, then the same push from outside.
    h = start_node(*LOCKSTEP, "-p", "real_time_factor:=0.0",
                   "-p", "fidelity.compressibility.enabled:=true")
    internal, *_ = h.jump()
    assert internal.success, internal.message
    assert all(r.successful for r in set_params(h, control__source="external"))
    h.clear()
    Loop(h, paper_jump())
    resp = reset(h)
    assert resp.success, resp.message
    (live,) = live_results(h)[:1]
    # RODAS3 restarted every 1 ms takes other steps than the run to completion: equal well
    # within its tolerance (measured 5.7e-9 on the velocity, 5.3e-9 on the time, 6.6e-9 on
    # the supply energy), and unlike the paper model's 1.1518.
    close("takeoff velocity vs the internal jump", live.takeoff_velocity, internal.takeoff_velocity, 6e-8)
    close("separation time vs the internal jump", live.separation_time, internal.separation_time, 6e-8)
    close("supply energy vs the internal jump", live.supply_energy, internal.supply_energy, 7e-8)
    plausible("takeoff velocity moved from the paper model's 1.1518 (m/s)",
              abs(live.takeoff_velocity - 1.1518), 1e-3, float("inf"))
    assert live.end_reason == internal.end_reason == "separation"


def test_free_running_full_open_within_the_hold(start_node):
    # The watchdog is not under test here: a 50 ms stall of the rclpy callback on a busy
    # machine would close the valve mid-push.
    h = start_node(*EXTERNAL, "-p", "control.command_timeout:=1.0")
    Loop(h, paper_jump())
    live = live_results(h)[0]
    paper = sim_jump()
    # The push starts at the period the first command arrives in and holds u = 1 (ZOH):
    # the same push, shifted by whole periods (measured 2.5e-11 on the velocity, 2.6e-9
    # of a period on the shift, as in lock-step).
    close("takeoff velocity vs hopper_sim's jump", live.takeoff_velocity, paper["takeoff_velocity"], 3e-10)
    shift = live.separation_time - paper["separation_time"]
    assert shift > 0.0
    within("separation shift off whole 1 ms periods (periods)", abs(shift * 1000.0 - round(shift * 1000.0)), 3e-8)


def test_pd_controller_example_holds_50_mm(start_node):
    h = start_node(*EXTERNAL, *VERTICAL, *LOCKSTEP)
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
    out = subprocess.run(
        [sys.executable, str(REPO / "launch_scripts" / "valve_controller.py"), "pd", "--duration", "1.0"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "pd: x = 0.04" in out.stdout or "pd: x = 0.05" in out.stdout, out.stdout
    x = h.piston.snapshot()
    late = [s for s in x if s.time >= 0.5]
    # Within 1 mm of 50 mm (measured 0.11 mm).
    assert late
    within("PD hold after 0.5 s: position off 50 mm, over 50 mm", max(abs(s.position - 0.05) for s in late) / 0.05,
           0.02)


def test_paper_jump_example(start_node):
    start_node(*EXTERNAL, *LOCKSTEP)
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
    out = subprocess.run(
        [sys.executable, str(REPO / "launch_scripts" / "valve_controller.py"), "paper-jump"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "v=1.1518 m/s" in out.stdout, out.stdout


def test_watchdog_closes_the_valve_and_bad_openings_are_refused(start_node):
    # A 0.5 s watchdog (the default is 50 ms): the bursts below send every 5 ms, and a
    # loaded machine stalls this rclpy process by up to ~50 ms; 0.5 s keeps 10x over that,
    # so the watchdog fires only in the silence the test makes.
    h = start_node(*EXTERNAL, *VERTICAL, "-p", "control.command_timeout:=0.5")
    log = rosout(h)
    pub = h.node.create_publisher(ValveCommand, f"{h.ns}/valve_command", COMMAND_QOS)
    wait_for(lambda: pub.get_subscription_count() > 0, 10, "~/valve_command subscriber")

    def send(u, n=1):
        for _ in range(n):
            c = ValveCommand()
            c.opening = u
            pub.publish(c)
            time.sleep(0.005)

    def dog():
        return [m.msg for m in log.snapshot() if "watchdog" in m.msg]

    # (Before the first command the watchdog has closed the valve once already, and says
    # it is back with the first one.)
    # A reversed valve at rest: the leg stays on its stop, the opening is the command's.
    send(-0.3, 40)
    h.wait(lambda: any(s.valve_opening == -0.3 for s in h.piston.snapshot()), 5, "opening -0.3")
    # Bad openings: refused, one line for the burst, the last good opening stays.
    send(float("nan"))
    send(float("inf"))
    send(1.5)
    send(-2.0)
    send(-0.3, 5)
    before = len(dog())
    time.sleep(0.2)
    refused = [m.msg for m in log.snapshot() if m.level == 30 and "valve_command refused" in m.msg]
    assert len(refused) == 1, refused
    assert "nan" in refused[0].lower() and "-0.3" in refused[0]
    # Silence: 0.5 s of simulated time later the valve closes, said once.
    h.piston.clear()
    time.sleep(1.5)
    x = h.piston.snapshot()
    assert x and x[-1].valve_opening == 0.0
    new = dog()[before:]
    assert len(new) == 1 and "valve closed" in new[0], new
    # Commands return: said once more, the valve follows again.
    send(-0.2, 20)
    h.wait(lambda: any(s.valve_opening == -0.2 for s in h.piston.snapshot()), 5, "opening -0.2")
    new = dog()[before:]
    assert len(new) == 2 and "back" in new[1], new


def test_lockstep_runs_are_identical_and_clock_is_rosgraph(start_node):
    h = start_node(*EXTERNAL, *VERTICAL, *LOCKSTEP)
    clock = Recorder(h.node, Clock, "/clock", QoSProfile(depth=10))
    runs = []
    for k in range(2):
        if k:
            resp = reset(h)
            assert resp.success, resp.message
        loop = Loop(h, pd())
        h.wait(lambda: len([s for s in loop.snapshot() if s.time >= 0.3]) > 0, 60, "0.3 s of lock-step")
        h.node.destroy_subscription(loop.sub)
        h.node.destroy_publisher(loop.pub)
        trace = [(s.time, s.position, s.velocity, s.valve_opening) for s in loop.snapshot() if s.time <= 0.3]
        runs.append(trace)
    assert len(runs[0]) == 301, len(runs[0])
    assert runs[0] == runs[1]
    assert max(p for _, p, _, _ in runs[0]) > 0.04
    assert len(clock) > 0
    types = dict(h.node.get_topic_names_and_types())
    assert types["/clock"] == ["rosgraph_msgs/msg/Clock"], types["/clock"]


def test_no_clock_topic_and_bad_settings_refused(start_node):
    h = start_node()
    time.sleep(0.5)
    types = dict(h.node.get_topic_names_and_types())
    assert "/clock" not in types, types.get("/clock")
    bad = set_params(h, control__source="remote")
    assert not bad[0].successful and "internal or external" in bad[0].reason
    bad = set_params(h, control__command_timeout=-0.1)
    assert not bad[0].successful
    # Reset while internal says so; jumps run as before.
    resp = reset(h)
    assert not resp.success and "internal" in resp.message
    result, *_ = h.jump()
    assert result.success  # 1.15177 m/s: 2.3e-5 relative off the 5 digits
    close("takeoff velocity vs the paper model's 1.1518 m/s", result.takeoff_velocity, 1.1518, 2.5e-4)
    # A change to lock-step needs a restart (the /clock publisher exists only then).
    assert all(r.successful for r in set_params(h, control__source="external", control__lockstep=True))
    resp = reset(h)
    assert not resp.success and "restart" in resp.message


def test_robot_topics(start_node):
    from std_msgs.msg import String

    h = start_node(*EXTERNAL, *VERTICAL)
    # Joined late (transient_local, as RViz does): the latched URDF arrives.
    desc = Recorder(h.node, String, "/robot_description", RESULT_QOS)
    h.wait(lambda: len(desc) > 0, 10, "/robot_description")
    urdf = desc.snapshot()[0].data
    assert '<joint name="leg_extension" type="prismatic">' in urdf and 'upper="0.1"' in urdf
    types = dict(h.node.get_topic_names_and_types())
    assert types["/joint_states"] == ["sensor_msgs/msg/JointState"]
    assert types["/tf"] == ["tf2_msgs/msg/TFMessage"]
    assert types["/robot_description"] == ["std_msgs/msg/String"]


def test_joint_states_between_jumps(start_node):
    # Internal mode: the leg is shown at rest before the first jump and, after a jump,
    # where it ended, at joint_state_rate_hz (100 Hz) of wall time, freshly stamped.
    from sensor_msgs.msg import JointState

    h = start_node("-p", "real_time_factor:=0.0")
    js = Recorder(h.node, JointState, "/joint_states", STATE_QOS)
    h.wait(lambda: len(js) >= 10, 10, "joint states before any jump")
    assert all(list(m.position) == [0.0] and m.name == ["leg_extension"] for m in js.snapshot())
    result, _, _, piston = h.jump()
    assert result.success
    n = len(js)
    h.wait(lambda: len(js) >= n + 10, 10, "joint states after the jump")
    last = js.snapshot()[-1]
    assert last.position[0] == piston[-1].position and last.position[0] > 0.05
    now = time.time()
    stamp = last.header.stamp.sec + last.header.stamp.nanosec * 1e-9
    plausible("joint state stamp's age (s), fresh", abs(now - stamp), 0.0, 5.0)



COMPRESSIBLE = ("-p", "fidelity.compressibility.enabled:=true")


def pulse_law(seconds=0.051):
    """Fully open for the first `seconds` of the run's time it answers, then closed."""
    t0 = []

    def law(s):
        if not t0:
            t0.append(s.time)
        return 1.0 if s.time - t0[0] < seconds - 1e-9 else 0.0

    return law


def bounces_settle(h, quiet_s):
    """Waits until the run's simulated time is `quiet_s` s past its last hop (simulated
    time: a loaded machine slows a free-running node down, not its physics); the hops."""

    def quiet():
        hops, x = live_hops(h), h.piston.snapshot()
        return hops and x and x[-1].time > hops[-1].separation_time + quiet_s

    h.wait(quiet, 180, "the bounces to end")
    return live_hops(h)


def live_hops(h):
    return [r for r in h.results.snapshot() if r.success and r.hop >= 1 and r.hops == 0]


@pytest.mark.parametrize("model", ["paper", "compressible"])
def test_a_51_ms_pulse_comes_to_rest_free_running(start_node, model):
    # The issue a user hit: one full-open command, then the watchdog closes the valve; the
    # charged gas bounces the leg on its closed valve. With the rest rule the bounces end
    # (leg.rest_velocity 0.05 m/s): src/live.rs measures 75 hops on the paper model and
    # 11 with compressible oil, at 1 kHz. Free-running, the pulse is as long as the
    # commands keep coming, so the count differs a little from run to run.
    h = start_node(*EXTERNAL, *VERTICAL, *(COMPRESSIBLE if model == "compressible" else ()))
    log = rosout(h)
    loop = Loop(h, pulse_law())
    # Answer states for 51 ms of the run's time, then fall silent (the watchdog closes
    # the valve 50 ms later).
    h.wait(lambda: any(s.time - loop.snapshot()[0].time >= 0.051 for s in loop.snapshot()), 10, "the pulse")
    h.node.destroy_subscription(loop.sub)
    hops = bounces_settle(h, 2.0)
    assert len(hops) >= 1
    speeds = [r.takeoff_velocity for r in hops]
    assert min(speeds) >= 0.05, speeds
    # At rest: in stance, not moving, stream still going.
    h.piston.clear()
    h.wait(lambda: len(h.piston) >= 50, 10, "states at rest")
    x = h.piston.snapshot()
    assert all(s.in_contact for s in x), x[-1]
    if model == "paper":
        assert all(s.velocity == 0.0 and s.position == x[0].position for s in x), x[-1]  # measured exactly
    else:
        # Compressible oil: the closed leg's last ripple on its oil spring, which decays over
        # seconds, its size set by the free-running pulse: 4.8e-4 m/s and 6.8 um seen 2 s
        # after the last hop. Nearly still, wide on purpose.
        plausible("velocity at rest, the oil spring's ripple (m/s)", max(abs(s.velocity) for s in x), 0.0, 1e-3)
        plausible("position range at rest, the ripple (m)", max(s.position for s in x) - min(s.position for s in x),
                  0.0, 1e-4)
    # Hop lines on /rosout: at most 5 a second, the rest counted; each hop a JumpResult.
    msgs = [m.msg for m in log.snapshot() if m.msg.startswith("live run")]
    lines = [m for m in msgs if ", hop " in m]
    held = sum(int(m.split(": ")[1].split()[0]) for m in msgs if "more hop lines not logged" in m)
    held += sum(int(m.rsplit("(", 1)[1].split()[0]) for m in lines if "similar lines not logged" in m)
    # Every hop has its line or is counted (the results this subscriber got, with its
    # depth of 1, can be fewer: a burst of hops outruns it).
    total = len(lines) + held
    assert len(hops) <= total < 500, (len(lines), held, len(hops))
    if total > 10:
        assert held > 0, msgs


@pytest.mark.parametrize("model", ["paper", "compressible"])
def test_a_51_ms_pulse_comes_to_rest_in_lockstep(start_node, model):
    # Lock-step, the same pulse is exactly 51 periods: the count is the unit test's.
    h = start_node(*EXTERNAL, *VERTICAL, *LOCKSTEP, *(COMPRESSIBLE if model == "compressible" else ()))
    loop = Loop(h, pulse_law())
    # Paper: the last hop at 4.35 s of the run's time, compressible at 0.72 s.
    h.wait(lambda: any(s.time >= 6.0 for s in loop.snapshot()), 180, "6 s of lock-step")
    hops = live_hops(h)
    speeds = [r.takeoff_velocity for r in hops]
    if model == "paper":
        # Bit for bit the run of src/live.rs's a_bouncing_leg_comes_to_rest.
        assert len(hops) == 75, (len(hops), speeds)
    assert 1 <= len(hops) < 200 and min(speeds) >= 0.05, speeds
    assert all(b < a for a, b in zip(speeds, speeds[1:])), speeds
    assert all(r.separation_time < 5.0 for r in hops)
    late = [s for s in loop.snapshot() if s.time >= 5.0]
    assert late and all(s.in_contact for s in late), late[-1]
    if model == "paper":
        assert all(s.velocity == 0.0 for s in late), late[-1]  # measured exactly
    else:
        # The oil spring's ripple after 5 s (the last hop at 0.72 s): measured 1.5e-6 m/s.
        within("velocity at rest after 5 s (m/s)", max(abs(s.velocity) for s in late), 1e-5)


def test_reset_during_a_bounce_then_a_parameter_change(start_node):
    # A user's other live-mode paths: ~/reset while the leg bounces, and a parameter set
    # during a run, which the next reset takes.
    h = start_node(*EXTERNAL, *VERTICAL, *LOCKSTEP)
    log = rosout(h)
    loop = Loop(h, pulse_law())
    h.wait(lambda: len(live_hops(h)) >= 3, 60, "three bounces")
    first = live_hops(h)[0]
    assert first.precharge_pressure == 9.23e6, first.precharge_pressure
    # A parameter set mid-run: accepted, pending until the reset (said once).
    ok = set_params(h, accumulator__precharge_pressure=8.0e6)
    assert ok[0].successful, ok[0].reason
    h.wait(lambda: any("parameter change pending" in m.msg for m in log.snapshot()), 10, "the pending note")
    # Reset mid-bounce: answered, and the new run starts from rest at t = 0.
    h.node.destroy_subscription(loop.sub)
    h.results.clear()
    resp = reset(h)
    assert resp.success and "live run 2" in resp.message, resp.message
    loop = Loop(h, pulse_law())
    h.wait(lambda: len(live_hops(h)) >= 1, 60, "the new run's first hop")
    states = loop.snapshot()
    assert states[0].time == 0.0 and states[0].position == 0.0 and states[0].velocity == 0.0, states[0]
    hop = live_hops(h)[0]
    assert hop.jump_id != first.jump_id
    # The new precharge is in force: the same pulse, another takeoff.
    assert hop.precharge_pressure == 8.0e6, hop.precharge_pressure
    assert hop.takeoff_velocity != first.takeoff_velocity
    assert h.proc.poll() is None
