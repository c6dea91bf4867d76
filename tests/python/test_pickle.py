"""Pickle round trips: Params, results, simulations and snapshots (a loaded snapshot
continues bit for bit)."""

import pickle

import numpy as np

from hopper_py_support import require_package

require_package()

import hopper_actuator as ha


def roundtrip(x):
    return pickle.loads(pickle.dumps(x))


def test_params():
    p = ha.Params({"accumulator.precharge_pressure": 9.0e6, "fidelity.compressibility.enabled": True,
                   "leg.orientation": "vertical"})
    q = roundtrip(p)
    assert q == p and q.to_dict() == p.to_dict() and q is not p
    assert roundtrip(ha.Params()) == ha.Params()


def test_results():
    r = ha.jump(rate_hz=1000)
    q = roundtrip(r)
    assert q.to_dict() == r.to_dict() and q.events == r.events
    assert q.takeoff_velocity == r.takeoff_velocity
    assert all(np.array_equal(q.trace[k], r.trace[k]) for k in r.trace)
    h = ha.hops(n=2, rate_hz=500)
    g = roundtrip(h)
    assert g.to_dict() == h.to_dict() and all(np.array_equal(g.trace[k], h.trace[k]) for k in h.trace)
    grid = ha.sweep(None, [4e-5], [8e6, 9e6])
    assert all(np.array_equal(roundtrip(grid)[k], grid[k]) for k in grid)


def test_simulation_and_snapshot():
    params = ha.Params({"fidelity.compressibility.enabled": True})
    sim = ha.Simulation(params, rate_hz=2000)
    for k in range(1, 21):
        sim.advance_to(k * 1e-3, 0.8 if k % 2 else 1.0)
    snap = sim.snapshot()
    loaded_sim, loaded_snap = roundtrip(sim), roundtrip(snap)
    assert loaded_sim.time == sim.time and loaded_sim.state == sim.state
    other = ha.Simulation(params, rate_hz=2000)
    other.restore(loaded_snap)
    a, b, c = sim.advance_to(1.0), other.advance_to(1.0), loaded_sim.advance_to(1.0)
    for name in a["samples"]:
        assert np.array_equal(a["samples"][name], b["samples"][name])
        assert np.array_equal(a["samples"][name], c["samples"][name])
    assert a["events"] == b["events"] == c["events"]
    assert sim.state == other.state == loaded_sim.state
