"""The `~/hop` action, `~/stop` and `/diagnostics` through rclpy, as `ros2 action
send_goal /hopper_actuator/hop hopper_actuator/action/Hop "{hops: 3}" --feedback` and
`ros2 service call /hopper_actuator/stop std_srvs/srv/Trigger` use them: every goal comes
from a fresh rclpy node with its own ActionClient (what a new ros2 CLI process is), so
each test also covers discovery of a client that was not there before.

Queue rule: one run at a time; a goal (or ~/jump command) while one runs is refused with
the reason. Cancel and ~/stop take the same safe path: the valve closes, a vertical leg
finishes its flight and lands on the closed valve, no further push."""

import math
import time

from conftest import require

require("rclpy")
require("hopper_actuator.msg")
require("hopper_actuator.action")
require("diagnostic_msgs.msg")

from action_msgs.msg import GoalStatus  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from hopper_actuator.action import Hop  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from accuracy import close, within  # noqa: E402
from conftest import (  # noqa: E402
    COMMAND_QOS,
    JumpCommand,
    PistonState,
    Recorder,
    wait_for,
)

HEIGHT = JumpCommand.MODE_TARGET_HEIGHT
LOG_QOS = COMMAND_QOS  # reliable, volatile; depth 10 is plenty for the lines we look for


def vertical(start_node, *extra):
    """A vertical leg published in real time (real_time_factor 1), so a run lasts long
    enough to be followed, cancelled and stopped."""
    return start_node("-p", "leg.orientation:=vertical", *extra)


class Client:
    """A fresh rclpy node with an ActionClient on ~/hop (a new ros2 CLI process)."""

    def __init__(self, h):
        self.h = h
        self.node = h.ros.new_node("hop_client")
        self.client = ActionClient(self.node, Hop, f"{h.ns}/hop")
        assert self.client.wait_for_server(timeout_sec=10), "~/hop server not discovered"
        self.feedback = []  # (monotonic receive time, feedback)
        self.handle = None

    def _fb(self, msg):
        self.feedback.append((time.monotonic(), msg.feedback))

    def send(self, timeout=10.0, **goal):
        g = Hop.Goal()
        for k, v in goal.items():
            setattr(g, k, v)
        fut = self.client.send_goal_async(g, feedback_callback=self._fb)
        wait_for(fut.done, timeout, "the goal response")
        self.handle = fut.result()
        return self.handle

    def result(self, timeout=30.0):
        fut = self.handle.get_result_async()
        wait_for(fut.done, timeout, "the goal's result")
        return fut.result()

    def cancel(self, timeout=10.0):
        fut = self.handle.cancel_goal_async()
        wait_for(fut.done, timeout, "the cancel response")
        return fut.result()

    def close(self):
        self.client.destroy()
        self.h.ros.remove_node(self.node)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def rosout(h):
    r = Recorder(h.node, Log, "/rosout", LOG_QOS)
    wait_for(lambda: r.sub.get_publisher_count() > 0, 10, "/rosout publisher")
    time.sleep(0.3)
    return r


def lines(log, text):
    return [m.msg for m in log.snapshot() if text in m.msg]


def call_stop(h, timeout=10.0):
    cli = h.node.create_client(Trigger, f"{h.ns}/stop")
    assert cli.wait_for_service(timeout_sec=10)
    t0 = time.monotonic()
    fut = cli.call_async(Trigger.Request())
    wait_for(fut.done, timeout, "~/stop response")
    dt = time.monotonic() - t0
    h.node.destroy_client(cli)
    return fut.result(), dt


# JumpResult fields a goal's result and the topic path must agree on (all but the header,
# the jump_id and the message, which names the jump_id).
FIELDS = [
    "success", "end_reason", "takeoff_velocity", "kinetic_energy", "supply_energy",
    "energy_residual", "work_amplification", "separation_time", "separation_position",
    "peak_power", "precharge_pressure", "accumulator_volume", "accumulator_enabled",
    "peak_chamber_a_pressure", "peak_chamber_b_pressure", "peak_gas_pressure", "sample_count",
    "mode", "target", "hop", "hops", "apex_height", "peak_landing_force",
    "landing_energy_recovered",
]


def test_goal_feedback_and_result_equal_the_topic_path(start_node):
    h = vertical(start_node)
    with Client(h) as c:
        gh = c.send(mode=HEIGHT, target=0.03, hops=3)
        assert gh.accepted
        res = c.result()
        assert res.status == GoalStatus.STATUS_SUCCEEDED
        r = res.result
        assert r.success, r.message
        assert [x.hop for x in r.hops] == [1, 2, 3]
        # Each hop's cutoff is searched to the target height: hop 1 from rest to 1 ulp, the
        # later ones, shot from their landing, to 1.1e-11 relative (measured).
        worst = max(abs(x.apex_height - 0.03) for x in r.hops)
        within("apex height at the 0.03 m target, worst hop, relative", worst / 0.03, 1e-10)
        # Feedback at feedback_rate_hz (50) on the wall clock, over the whole run: throttled,
        # not one per 1 kHz state sample, and not absent. The bounds are 10x either side of
        # 50 Hz, which a loaded machine meets (its rate is measured by
        # tests/bench_timing.py, not judged here).
        times = [t for t, _ in c.feedback]
        assert len(times) > 20, len(times)
        rate = (len(times) - 1) / (times[-1] - times[0])
        print(f"feedback: {len(times)} messages at {rate:.2f} Hz")
        assert 5.0 < rate < 500.0, rate
        assert len(times) < sum(x.sample_count for x in r.hops) / 5, len(times)
        fb = [f for _, f in c.feedback]
        assert [f.hop for f in fb] == sorted(f.hop for f in fb) and fb[-1].hop == 3
        assert {f.phase for f in fb} == {0, 1, 2}
        assert all(f.jump_id == 1 for f in fb)
        # Feedback times follow the simulated time, paced (10x under real time at most:
        # a loaded machine slows the pacing, it never stops it).
        assert fb[-1].time > 0.1 * (times[-1] - times[0])
        assert max(f.height for f in fb) > 0.03
        assert max(f.gas_pressure for f in fb) > 0
        # The same command on ~/jump gives the same JumpResults.
        h.clear()
        h.send(mode=HEIGHT, target=0.03, hops=3)
        topic = h.wait_results(3, timeout=20)
        assert [t.jump_id for t in topic] == [2, 2, 2]
        for a, b in zip(r.hops, topic):
            for f in FIELDS:
                assert getattr(a, f) == getattr(b, f), (f, getattr(a, f), getattr(b, f))
            assert a.jump_id == 1


def test_cancel_mid_flight_lands_safely(start_node):
    # At a tenth of real time hop 2's flight and landing last ~2 s on the wall clock: the
    # cancel, sent when the feedback shows that flight, reaches the node within it on a
    # loaded machine too (a cancel takes ~10-100 ms; at real time the window is ~0.2 s).
    h = vertical(start_node, "-p", "real_time_factor:=0.1")
    with Client(h) as c:
        assert c.send(mode=HEIGHT, target=0.03, hops=6).accepted
        # Cancel in hop 2's flight, before its apex (feedback tells where the leg is).
        wait_for(
            lambda: any(f.hop == 2 and f.phase == PistonState.PHASE_FLIGHT for _, f in c.feedback),
            10,
            "hop 2's flight in the feedback",
        )
        n_before = len(h.piston)
        resp = c.cancel()
        assert len(resp.goals_canceling) == 1
        res = c.result()
        assert res.status == GoalStatus.STATUS_CANCELED
        r = res.result
        assert not r.success
        assert "cancelled" in r.message and "2 of 6 hop(s) done" in r.message, r.message
        # Hop 2 was in flight: it lands (on the closed valve) and counts; no third push.
        assert [x.hop for x in r.hops] == [1, 2]
        close("hop 1's apex height at the 0.03 m target", r.hops[0].apex_height, 0.03, 2e-15)  # measured 1 ulp
        assert r.hops[1].landing_energy_recovered > 0
        # No excess pressure: the closed valve keeps the oil the accumulator still held at
        # takeoff (a full hop's retraction vents it to tank), so the gas takes the landing
        # from a higher start (measured 204 bar against 159 bar for hop 1), still below
        # the 210 bar supply and far below the 350 bar rating /diagnostics checks.
        for x in r.hops:
            assert max(x.peak_gas_pressure, x.peak_chamber_a_pressure, x.peak_chamber_b_pressure) < 2.1e7, x
        assert r.hops[1].peak_gas_pressure > r.hops[0].peak_gas_pressure
        print(f"cancel: {r.message}; peak gas {r.hops[0].peak_gas_pressure / 1e5:.1f} bar (hop 1), "
              f"{r.hops[1].peak_gas_pressure / 1e5:.1f} bar (cancelled landing)")
        # The state after the cancel: the leg came down and is at rest on the ground,
        # the valve closed, and nothing more is published.
        time.sleep(0.5)
        piston = h.piston.snapshot()
        assert len(piston) > n_before
        after = piston[n_before:]
        assert any(p.phase == PistonState.PHASE_LANDING for p in after)
        last = piston[-1]
        assert last.phase == PistonState.PHASE_LANDING and last.in_contact
        assert last.velocity == 0.0 and last.valve_opening == 0.0
        assert all(p.phase != PistonState.PHASE_STANCE or p.time < r.hops[1].separation_time for p in after)
        n = len(h.piston)
        time.sleep(0.3)
        assert len(h.piston) == n
        # The topic path saw the same two hops, and the node takes a new goal at once.
        assert [x.hop for x in h.results.snapshot()] == [1, 2]
        with Client(h) as c2:
            assert c2.send(hops=1).accepted
            assert c2.result().status == GoalStatus.STATUS_SUCCEEDED


def test_goal_while_busy_is_rejected_with_the_reason(start_node):
    h = vertical(start_node)
    log = rosout(h)
    with Client(h) as a, Client(h) as b:
        assert a.send(mode=HEIGHT, target=0.03, hops=5).accepted
        wait_for(lambda: len(a.feedback) > 0, 10, "feedback of the first goal")
        gb = b.send(hops=3)
        assert not gb.accepted
        wait_for(lambda: lines(log, "rejected: a jump is running"), 5, "the rejection's reason on /rosout")
        # The topic path follows the same rule.
        h.send(hops=1)
        wait_for(lambda: any(not r.success for r in h.results.snapshot()), 5, "the refused ~/jump")
        refused = [r for r in h.results.snapshot() if not r.success]
        assert "a jump is running" in refused[0].message
        # The first goal is not disturbed.
        a.cancel()
        assert a.result().status == GoalStatus.STATUS_CANCELED


def test_a_result_nobody_asks_for_does_not_hold_the_node(start_node):
    h = vertical(start_node)
    with Client(h) as a:
        # A client that sends a goal and never asks for its result.
        assert a.send(mode=HEIGHT, target=0.03, hops=1).accepted
        h.wait_results(1, timeout=10)
        time.sleep(0.2)
        # The next goal is taken at once (the result waits aside for its request, 60 s).
        with Client(h) as b:
            t0 = time.monotonic()
            assert b.send(mode=HEIGHT, target=0.03, hops=1).accepted
            # At once, not after the 60 s the result waits: measured 10-50 ms, 2 s is 40x.
            assert time.monotonic() - t0 < 2.0
            assert b.result().status == GoalStatus.STATUS_SUCCEEDED
        # And the first client still gets its result when it asks.
        res = a.result()
        assert res.status == GoalStatus.STATUS_SUCCEEDED and [x.jump_id for x in res.result.hops] == [1]


def test_nan_target_is_rejected_and_nothing_changes(start_node):
    h = vertical(start_node)
    log = rosout(h)
    with Client(h) as c:
        assert not c.send(mode=JumpCommand.MODE_TARGET_VELOCITY, target=math.nan).accepted
        wait_for(lambda: lines(log, "target must be a finite number"), 5, "the reason on /rosout")
        time.sleep(0.3)
        assert len(h.piston) == 0 and len(h.results) == 0
        # Still idle: the next goal runs as jump 1.
        assert c.send(hops=1).accepted
        res = c.result()
        assert res.status == GoalStatus.STATUS_SUCCEEDED
        assert [x.jump_id for x in res.result.hops] == [1]


def test_stop_aborts_a_100_hop_topic_command(start_node):
    h = vertical(start_node)
    # 100 max-effort hops: 35.3 s of simulated time, published in real time.
    h.send(hops=100)
    first = h.wait_results(1, timeout=10)[0]  # hop 1 is done: the run is under way
    assert first.success and first.hops == 100, first.message
    resp, dt = call_stop(h)
    assert resp.success, resp.message
    assert "stopped by ~/stop" in resp.message and "of 100 hop(s) done" in resp.message, resp.message
    # Answered once the leg is at rest: within one hop's remaining flight and landing
    # (a hop is ~0.35 s; measured 0.1-0.4 s, tests/bench_timing.py), not after the rest of
    # the run (35 s). The bound, 6 s, keeps 10x over what a loaded machine takes.
    print(f"~/stop answered after {dt * 1e3:.0f} ms: {resp.message}")
    assert dt < 6.0, dt
    results = h.results.snapshot()
    assert 1 <= len(results) <= 3 and all(r.success for r in results)
    time.sleep(0.3)
    n = len(h.piston)
    last = h.piston.snapshot()[-1]
    assert last.velocity == 0.0 and last.valve_opening == 0.0 and last.in_contact
    time.sleep(0.5)
    assert len(h.piston) == n
    # Nothing runs now: a second ~/stop says so, and a new command runs.
    resp, _ = call_stop(h)
    assert resp.success and "nothing to stop" in resp.message
    h.clear()
    h.send(hops=1)
    r = h.wait_results(1, timeout=10)[-1]
    assert r.success and r.jump_id == 2


def test_diagnostics_at_1_hz_with_the_values(start_node):
    h = start_node("-p", "real_time_factor:=0.0")
    diag = Recorder(h.node, DiagnosticArray, "/diagnostics", COMMAND_QOS)
    h.wait(lambda: len(diag) >= 4, 8, "4 /diagnostics messages")
    stamps = diag.stamps[:4]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    # 1 Hz, not 2 Hz nor stalled: within 0.5 s of the period, 10x the ~50 ms a loaded
    # machine delays a receive (the period itself: tests/bench_timing.py).
    assert all(0.5 < g < 2.0 for g in gaps), gaps

    def latest():
        s = diag.snapshot()[-1].status
        assert len(s) == 1
        return s[0], {kv.key: kv.value for kv in s[0].values}

    st, v = latest()
    assert st.level == DiagnosticStatus.OK and st.name.startswith("hopper_actuator")
    assert float(v["supply_pressure [Pa]"]) == 2.1e7 and float(v["rated_pressure [Pa]"]) == 3.5e7
    assert v["jumps_run"] == "0" and v["jumps_refused"] == "0" and v["last_run_jump_id"] == "none"
    assert v["watchdog"].startswith("inactive")
    # A jump: its peak pressures (the largest of the JumpResult's) and no cavitation.
    r, pressures, _, _ = h.jump()
    peak = max(r.peak_chamber_a_pressure, r.peak_chamber_b_pressure, r.peak_gas_pressure,
               *(max(p.chamber_a, p.chamber_b, p.gas) for p in pressures))
    # A refused command (NaN target) is counted with its reason.
    h.send(mode=JumpCommand.MODE_TARGET_VELOCITY, target=math.nan)
    n = len(diag)
    h.wait(lambda: len(diag) >= n + 2, 4, "two more /diagnostics messages")
    st, v = latest()
    assert v["jumps_run"] == "1" and v["last_run_jump_id"] == "1"
    assert float(v["last_run_peak_pressure [Pa]"]) == peak
    assert v["jumps_refused"] == "1" and "finite" in v["last_refusal"]
    assert v["last_run_stopped"] == "false"
    # The paper's jump ends when chamber A can no longer push (separation), not by
    # cavitation at the floor while the load still rises.
    assert v["last_run_cavitation_samples"] == "0"
    assert st.level == DiagnosticStatus.OK, st.message
    # A rating below the supply pressure is an ERROR that says why.
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    cli = h.node.create_client(SetParameters, f"{h.ns}/set_parameters")
    assert cli.wait_for_service(timeout_sec=10)
    req = SetParameters.Request()
    req.parameters = [Parameter("diagnostics.rated_pressure", Parameter.Type.DOUBLE, 2.0e7).to_parameter_msg()]
    fut = cli.call_async(req)
    wait_for(fut.done, 10, "set_parameters")
    assert fut.result().results[0].successful
    n = len(diag)
    h.wait(lambda: len(diag) >= n + 2, 4, "two more /diagnostics messages")
    st, v = latest()
    assert st.level == DiagnosticStatus.ERROR
    assert "supply pressure 210.00 bar above the rated 200.00 bar" in st.message, st.message
    # feedback_rate_hz is validated like every parameter: 0 Hz is refused, nothing changes.
    req.parameters = [Parameter("feedback_rate_hz", Parameter.Type.DOUBLE, 0.0).to_parameter_msg()]
    fut = cli.call_async(req)
    wait_for(fut.done, 10, "set_parameters")
    res = fut.result().results[0]
    assert not res.successful and "feedback_rate_hz" in res.reason, res.reason
