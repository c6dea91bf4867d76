"""The jump controller and the vertical hopping leg through the node, as a user's script
would drive them: a TARGET_HEIGHT jump, a 3-hop sequence, a TARGET_VELOCITY jump and
auto_precharge, checked against the core (`hopper_sim`) and against physics."""

from conftest import require

# Not an ImportError of conftest's names (or a skip): under HOPPER_REQUIRE_ROS a missing
# module fails the run, otherwise the module is skipped with the reason.
require("rclpy")
require("hopper_actuator.msg")

from accuracy import close, plausible, within  # noqa: E402
from conftest import JumpCommand, PistonState, sim_jump, wait_for  # noqa: E402

G = 9.80665
DT = 1e-3  # the state streams' sample period at state_rate_hz 1000 (s)


def vertical(start_node, *extra):
    return start_node("-p", "leg.orientation:=vertical", "-p", "real_time_factor:=0", *extra)


def test_target_height_jump(start_node):
    h = vertical(start_node)
    for target in (0.01, 0.03):
        r, pressures, flows, piston = h.jump(mode=JumpCommand.MODE_TARGET_HEIGHT, target=target)
        assert r.success, r.message
        # The cutoff is searched to the target: measured 3.5e-18 and 6.9e-18 m off, i.e. 1-2
        # ulp (relative 3.5e-16, 2.3e-16; was < 1e-3).
        close(f"apex height at the {target} m target", r.apex_height, target, 2e-15)
        assert r.mode == JumpCommand.MODE_TARGET_HEIGHT and r.target == target
        assert r.end_reason == "valve_cutoff"
        # Ballistic flight: the apex follows from the takeoff velocity (measured rel 1.7e-16;
        # was abs 1e-6).
        close("apex height = v^2/(2g)", r.apex_height, r.takeoff_velocity**2 / (2 * G), 2e-15)
        # The single hop has its flight and landing on the stream, in that order.
        phases = [p.phase for p in piston]
        order = [phases[0]] + [b for a, b in zip(phases, phases[1:]) if a != b]
        assert order == [PistonState.PHASE_STANCE, PistonState.PHASE_FLIGHT, PistonState.PHASE_LANDING]
        # Every flight sample on the parabola from the separation point: height
        # x_sep + v*(t - t_sep) - g/2*(t - t_sep)^2 (measured 1.2e-15 of the highest sample).
        flight = [p for p in piston if p.phase == PistonState.PHASE_FLIGHT]
        t_sep, x_sep, v = r.separation_time, r.separation_position, r.takeoff_velocity
        assert flight[0].time - DT < t_sep < flight[0].time
        samples = [(p.height, p.time - t_sep) for p in flight]
        worst = max(abs(x - (x_sep + v * dt - G / 2 * dt**2)) for x, dt in samples)
        top = max(p.height for p in flight)
        within("flight samples on the parabola, relative to the highest", worst / top, 1e-14)
        # The highest sample is below the apex by at most g*dt^2/8 (samples 1 ms apart
        # around the apex): a bound, not a tolerance (measured 1.1e-6 and 4.8e-7 of 1.23e-6).
        below = target - (max(p.height for p in piston) - x_sep)
        plausible("highest sample below the apex (m), at most g*dt^2/8", below, -1e-12, G * DT**2 / 8)
        # Plausibility (wide): a hard landing of several body weights (measured 3.3-4.0 mg),
        # some energy back in the gas.
        assert r.peak_landing_force > 200 * G and r.landing_energy_recovered > 0


def test_three_hops(start_node):
    h = vertical(start_node)
    h.clear()
    h.send(hops=3)
    results = h.wait_results(3, timeout=20)
    assert [r.hop for r in results] == [1, 2, 3]
    assert all(r.success and r.jump_id == 1 and r.hops == 3 for r in results)
    total = sum(r.sample_count for r in results)
    wait_for(lambda: len(h.piston) >= total, 10, f"{total} piston samples")
    piston = h.piston.snapshot()
    assert len(piston) == total
    # No gaps in time over the whole sequence: one time grid from 0, hop after hop
    # (measured: sample k at exactly k*1e-3 s; was 0.5 ms < dt < 1.5 ms).
    assert [p.time for p in piston] == [k * DT for k in range(len(piston))]
    phases = [p.phase for p in piston]
    order = [phases[0]] + [b for a, b in zip(phases, phases[1:]) if a != b]
    assert order == [PistonState.PHASE_STANCE, PistonState.PHASE_FLIGHT, PistonState.PHASE_LANDING] * 3
    for r in results:
        # Plausibility (wide): max-effort hops of a few cm (measured 47, 59, 65 mm) and a
        # landing of several body weights (3.7-4.8 mg).
        assert 0.02 < r.apex_height < 0.2, r
        assert r.landing_energy_recovered > 0 and r.peak_landing_force > 200 * G
    # The energetic bounce: later hops use less supply energy than the first.
    assert results[2].supply_energy < results[0].supply_energy
    # Contact flag follows the phase.
    assert all(p.in_contact == (p.phase != PistonState.PHASE_FLIGHT) for p in piston)


def test_target_velocity_and_auto_precharge(start_node):
    h = start_node("-p", "real_time_factor:=0")
    r, *_ = h.jump(mode=JumpCommand.MODE_TARGET_VELOCITY, target=0.9)
    # The cutoff is searched to the target velocity: measured 0 off (was < 0.009).
    assert r.success, r
    close("takeoff velocity at the 0.9 m/s target", r.takeoff_velocity, 0.9, 2e-15)
    # `hopper_sim jump --velocity` is the same command offline: the same numbers, bit for
    # bit (measured difference 0; was rel 1e-9).
    sim = sim_jump("--velocity", "0.9")  # fails if hopper_sim is not built
    assert sim["end_reason"] == "valve_cutoff" == r.end_reason
    for field in ("takeoff_velocity", "kinetic_energy", "supply_energy", "separation_time"):
        assert getattr(r, field) == sim[field], field
    # auto_precharge: the max-effort jump at the optimal precharge for this volume,
    # 92.3924 bar (242 Pa off the README's 92.39; was < 0.5e5) and amplification 1.68685
    # (the paper's 1.686; was 1.66 <= . <= 1.70).
    r, *_ = h.jump(auto_precharge=True)
    assert r.success, r
    close("auto precharge vs the README's 92.39 bar", r.precharge_pressure, 92.39e5, 2.5e3 / 92.39e5)
    close("amplification vs the paper's 1.686", r.work_amplification, 1.686, 0.005 / 1.686)
    sim = sim_jump("--auto-precharge")
    assert sim["precharge_pressure"] == r.precharge_pressure
    assert r.kinetic_energy == sim["kinetic_energy"]  # measured difference 0; was rel 1e-9


def test_compressible_leg_target_height_hops(start_node):
    """The same commands with oil compressibility and the 150 Hz spool on: each hop's
    cutoff is shot from its own landing, the foot mass flies with the leg, and the
    energy balance (with impacts and oil compression) still closes."""
    h = vertical(
        start_node,
        "-p", "fidelity.compressibility.enabled:=true",
        "-p", "fidelity.spool.enabled:=true",
    )
    h.clear()
    h.send(mode=JumpCommand.MODE_TARGET_HEIGHT, target=0.03, hops=3)
    results = h.wait_results(3, timeout=30)
    assert [r.hop for r in results] == [1, 2, 3]
    for r in results:
        assert r.success, r.message
        assert r.end_reason == "valve_cutoff"
        assert r.peak_landing_force > 200 * G and r.landing_energy_recovered > 0  # plausibility (wide)
    # Measured 0.50, 1.26, 0.46 um off (RODAS3 at stiff_rtol 1e-7; was < 1e-3).
    worst = max(abs(r.apex_height - 0.03) for r in results)
    within("apex height at the 0.03 m target, worst hop, relative", worst / 0.03, 1.2e-5 / 0.03)
    # Measured 8.1e-8 of the supply energy (was < 1e-6).
    supply = sum(x.supply_energy for x in results)
    within("energy residual over the supply, worst hop", max(abs(r.energy_residual) for r in results) / supply, 8e-7)
    total = sum(r.sample_count for r in results)
    wait_for(lambda: len(h.piston) >= total, 10, f"{total} piston samples")
    phases = [p.phase for p in h.piston.snapshot()]
    order = [phases[0]] + [b for a, b in zip(phases, phases[1:]) if a != b]
    assert order == [PistonState.PHASE_STANCE, PistonState.PHASE_FLIGHT, PistonState.PHASE_LANDING] * 3
    # Out of reach at this fidelity: answered with the maximum, and the node goes on.
    r, *_ = h.jump(mode=JumpCommand.MODE_TARGET_HEIGHT, target=0.5)
    assert not r.success and "reachable maximum" in r.message, r
    r, *_ = h.jump(mode=JumpCommand.MODE_TARGET_HEIGHT, target=0.02)
    assert r.success, r
    close("apex height at the 0.02 m target", r.apex_height, 0.02, 1e-3)  # measured 2.1 um off (was < 1e-3)
