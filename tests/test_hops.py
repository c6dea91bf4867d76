"""The jump controller and the vertical hopping leg through the node, as a user's script
would drive them: a TARGET_HEIGHT jump, a 3-hop sequence, a TARGET_VELOCITY jump and
auto_precharge, checked against the core (`hopper_sim`) and against physics."""

import math

import pytest

from conftest import JumpCommand, PistonState, isclose, sim_jump, wait_for

G = 9.80665


def vertical(start_node, *extra):
    return start_node("-p", "leg.orientation:=vertical", "-p", "real_time_factor:=0", *extra)


def test_target_height_jump(start_node):
    h = vertical(start_node)
    for target in (0.01, 0.03):
        r, pressures, flows, piston = h.jump(mode=JumpCommand.MODE_TARGET_HEIGHT, target=target)
        assert r.success, r.message
        assert abs(r.apex_height - target) < 1e-3, r
        assert r.mode == JumpCommand.MODE_TARGET_HEIGHT and r.target == target
        assert r.end_reason == "valve_cutoff"
        # Ballistic flight: the apex follows from the takeoff velocity.
        assert abs(r.apex_height - r.takeoff_velocity**2 / (2 * G)) < 1e-6
        # The single hop has its flight and landing on the stream, in that order.
        phases = [p.phase for p in piston]
        order = [phases[0]] + [b for a, b in zip(phases, phases[1:]) if a != b]
        assert order == [PistonState.PHASE_STANCE, PistonState.PHASE_FLIGHT, PistonState.PHASE_LANDING]
        apex = max(p.height for p in piston)
        takeoff = next(p for p in piston if p.phase == PistonState.PHASE_FLIGHT)
        # Samples are 1 ms apart, so the highest sample is within v*dt of the apex.
        assert abs((apex - takeoff.height) - target) < 2e-3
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
    # No gaps in time over the whole sequence.
    dt = [b.time - a.time for a, b in zip(piston, piston[1:])]
    assert max(dt) < 1.5e-3 and min(dt) > 0.5e-3
    phases = [p.phase for p in piston]
    order = [phases[0]] + [b for a, b in zip(phases, phases[1:]) if a != b]
    assert order == [PistonState.PHASE_STANCE, PistonState.PHASE_FLIGHT, PistonState.PHASE_LANDING] * 3
    for r in results:
        assert 0.02 < r.apex_height < 0.2, r
        assert r.landing_energy_recovered > 0 and r.peak_landing_force > 200 * G
    # The energetic bounce: later hops use less supply energy than the first.
    assert results[2].supply_energy < results[0].supply_energy
    # Contact flag follows the phase.
    assert all(p.in_contact == (p.phase != PistonState.PHASE_FLIGHT) for p in piston)


def test_target_velocity_and_auto_precharge(start_node):
    h = start_node("-p", "real_time_factor:=0")
    r, *_ = h.jump(mode=JumpCommand.MODE_TARGET_VELOCITY, target=0.9)
    assert r.success and abs(r.takeoff_velocity - 0.9) < 0.009, r
    # `hopper_sim jump --velocity` is the same command offline: the same numbers.
    sim = sim_jump("--velocity", "0.9")
    if sim is not None:
        assert sim["end_reason"] == "valve_cutoff" == r.end_reason
        for field in ("takeoff_velocity", "kinetic_energy", "supply_energy", "separation_time"):
            assert isclose(getattr(r, field), sim[field], rel=1e-9), field
    # auto_precharge: the max-effort jump at the optimal precharge for this volume.
    r, *_ = h.jump(auto_precharge=True)
    assert r.success and abs(r.precharge_pressure - 92.39e5) < 0.5e5, r
    assert 1.66 <= r.work_amplification <= 1.70
    sim = sim_jump("--auto-precharge")
    if sim is not None:
        assert sim["precharge_pressure"] == r.precharge_pressure
        assert isclose(r.kinetic_energy, sim["kinetic_energy"], rel=1e-9)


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
        assert abs(r.apex_height - 0.03) < 1e-3, r
        assert r.end_reason == "valve_cutoff"
        assert r.peak_landing_force > 200 * G and r.landing_energy_recovered > 0
        assert abs(r.energy_residual) < 1e-6 * sum(x.supply_energy for x in results)
    total = sum(r.sample_count for r in results)
    wait_for(lambda: len(h.piston) >= total, 10, f"{total} piston samples")
    phases = [p.phase for p in h.piston.snapshot()]
    order = [phases[0]] + [b for a, b in zip(phases, phases[1:]) if a != b]
    assert order == [PistonState.PHASE_STANCE, PistonState.PHASE_FLIGHT, PistonState.PHASE_LANDING] * 3
    # Out of reach at this fidelity: answered with the maximum, and the node goes on.
    r, *_ = h.jump(mode=JumpCommand.MODE_TARGET_HEIGHT, target=0.5)
    assert not r.success and "reachable maximum" in r.message, r
    r, *_ = h.jump(mode=JumpCommand.MODE_TARGET_HEIGHT, target=0.02)
    assert r.success and abs(r.apex_height - 0.02) < 1e-3, r
