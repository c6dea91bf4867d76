"""The package's runs against hopper_sim: the same settings give the same numbers, bit for
bit (the JSON's f64s, which json.loads reads back exactly), through both models; bad
parameters and options raise ValueError naming them, and change nothing."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from hopper_py_support import hopper_sim, require_package  # noqa: F401 (a fixture)

require_package()

import hopper_actuator as ha
from accuracy import plausible, rel_err, within

COMPRESSIBLE = {"fidelity.compressibility.enabled": True, "fidelity.spool.enabled": True}


def flags(changes):
    """hopper_sim's -p flags for a dict of parameter changes."""
    out = []
    for name, value in changes.items():
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        out += ["-p", f"{name}:={text}"]
    return out


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"accumulator.enabled": False},
        {"accumulator.precharge_pressure": 1.2e7, "accumulator.volume": 2e-5},
        COMPRESSIBLE,
        {"fidelity.compressibility.enabled": True, "accumulator.thermal_time_constant": 3.0,
         "cylinder.coulomb_friction": 50.0},
    ],
    ids=["paper", "no_accumulator", "120bar_20mL", "compressible_spool", "compressible_heat_seal"],
)
def test_jump_equals_hopper_sim_json(hopper_sim, changes):
    want = hopper_sim("jump", "--json", *flags(changes))
    r = ha.jump(ha.Params(changes))
    assert r.to_dict() == want
    # The attributes are the same numbers.
    for key, value in want.items():
        assert getattr(r, key) == value, key
    assert r.events == want["events"]


def test_the_compressible_model_is_a_different_jump(hopper_sim):
    paper, comp = ha.jump(), ha.jump(ha.Params(COMPRESSIBLE))
    # Plausibility: the oil's compliance and the spool's lag cost takeoff speed
    # (1.1518 -> 1.1473 m/s), and the audit has an oil compression line.
    plausible("the takeoff speed the compressible model costs (m/s)",
              paper.takeoff_velocity - comp.takeoff_velocity, 1e-3, 0.1)
    assert comp.energy["oil_compression"] != 0.0 and paper.energy["oil_compression"] == 0.0


def test_options_equal_hopper_sim(hopper_sim):
    want = hopper_sim("jump", "--json", "--opening", "0.5", "--rtol", "1e-9")
    assert ha.jump(opening=0.5, rtol=1e-9).to_dict() == want


def test_commanded_jump_equals_hopper_sim(hopper_sim):
    want = hopper_sim("jump", "--json", "--velocity", "1.0")
    r = ha.jump(mode="target_velocity", target=1.0)
    assert r.to_dict() == want
    assert r.end_reason == "valve_cutoff" and r.mode == 1
    assert ha.jump(auto_precharge=True).to_dict() == hopper_sim("jump", "--json", "--auto-precharge")


@pytest.mark.parametrize("changes", [{}, COMPRESSIBLE], ids=["paper", "compressible"])
def test_hops_equal_hopper_sim(hopper_sim, changes):
    want = hopper_sim("hop", "--json", "--hops", "3", "--height", "0.03", *flags(changes))
    r = ha.hops(ha.Params(changes), 3, target_height=0.03)
    assert r.to_dict() == want
    assert len(r.hops) == 3 and r.fidelity == ("compressible" if changes else "paper")
    assert ha.hops(n=2).to_dict() == hopper_sim("hop", "--json", "--hops", "2")


def test_optimum_equals_hopper_sim(hopper_sim):
    want = hopper_sim("optimize", "--json", "--volume", "2e-5")
    assert ha.optimize_precharge(volume=2e-5) == want


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [row[k] for row in rows] for k in rows[0]}


def test_trace_equals_hopper_sim_csv(hopper_sim, tmp_path):
    hopper_sim("jump", "--csv", "trace.csv", "--rate", "10000", json_out=False, cwd=tmp_path)
    want = read_csv(tmp_path / "trace.csv")
    trace = ha.jump(rate_hz=10000).trace
    assert len(trace["time_s"]) == len(want["time_s"]) > 700
    for name, column in want.items():
        got = trace[name]
        if got.dtype == bool:
            assert [str(b).lower() for b in got] == column, name
        else:
            assert got.dtype == np.float64
            # Rust prints the shortest text that parses back to the same f64.
            assert np.array_equal(got, np.array([float(x) for x in column])), name
    assert not trace["time_s"].flags.writeable


def test_sweep_equals_hopper_sim_csv(hopper_sim, tmp_path):
    hopper_sim("sweep", "--volumes", "1e-5,4e-5", "--precharge", "5e6:1.5e7:4.25e6",
               "--csv", "grid.csv", json_out=False, cwd=tmp_path)
    want = read_csv(tmp_path / "grid.csv")
    vols, pres = [1e-5, 4e-5], [float(p) for p in want["precharge_Pa"][:3]]
    got = ha.sweep(None, vols, pres)
    assert got["kinetic_energy_J"].shape == (2, 3)
    for name, column in want.items():
        flat = got[name].ravel()
        if name == "end_reason":
            assert list(flat) == column
        else:
            assert np.array_equal(flat, np.array([float(x) for x in column])), name
    # Any thread count: the same numbers.
    one = ha.sweep(None, vols, pres, threads=1)
    two = ha.sweep(None, vols, pres, threads=2)
    assert all(np.array_equal(one[k], two[k]) for k in one)


def test_stepping_in_1ms_with_the_valve_open_is_the_jump():
    # The paper model: the periods clip DOP853's steps, so the two agree to the
    # integrator's tolerance, not to the bit (tests/engine.rs: measured 5.3e-12 relative).
    # Measured: paper 2.5e-11 (velocity), 2.6e-12 s; compressible at stiff_rtol 1e-9
    # 3.4e-10, 1.7e-11 s.
    for params, tol, tol_t in [(ha.Params(), 3e-10, 3e-11), (ha.Params(COMPRESSIBLE), 4e-9, 2e-10)]:
        stiff = 1e-9  # RODAS3 at 1e-9: its clipped steps agree to 1e-9 (tests/engine.rs)
        whole = ha.jump(params, stiff_rtol=stiff)
        sim = ha.Simulation(params, stiff_rtol=stiff)
        k, samples = 0, 0
        while not sim.done:
            k += 1
            out = sim.advance_to(k * 1e-3, 1.0)
            samples += len(out["samples"]["time_s"])
            assert k < 1000
        hop = next(e["hop"] for e in sim.events if e["kind"] == "hop_done")
        dv = rel_err(hop["takeoff_velocity"], whole.takeoff_velocity)
        dt = abs(hop["takeoff_time"] - whole.separation_time)
        within("stepped takeoff velocity against the whole jump", dv, tol)
        within("stepped takeoff time against the whole jump (s)", dt, tol_t)
        assert sim.end_reason == whole.end_reason == "separation"
        assert samples == math.floor(whole.separation_time * 1000) + 1


def test_a_snapshot_continues_bit_for_bit():
    for params in [ha.Params(), ha.Params(COMPRESSIBLE)]:
        sim = ha.Simulation(params, rate_hz=5000)
        sim.advance_to(0.031)
        snap = sim.snapshot()
        a = sim.advance_to(1.0)
        sim.restore(snap)
        assert sim.time == snap.time
        b = sim.advance_to(1.0)
        for name in a["samples"]:
            assert np.array_equal(a["samples"][name], b["samples"][name]), name
        assert a["events"] == b["events"] and a["status"] == b["status"] == "ended"


def test_the_vertical_leg_steps_through_its_hops():
    sim = ha.Simulation(scenario="hops", hops=2)
    while not sim.done:
        sim.advance_to(sim.time + 0.01)
        assert sim.time < 5
    kinds = [e["kind"] for e in sim.events]
    assert kinds.count("hop_done") == 2 and kinds.count("apex") == 2
    assert sim.end_reason == "hops_done"
    assert sim.state["phase"] in ha.PHASES


def test_bad_parameters_raise_and_change_nothing():
    p = ha.Params(**{"load.mass": 150.0})
    before = p.to_dict()
    for bad, words in [
        ({"accumulator.precharge_pressure": -1.0}, ["accumulator.precharge_pressure", "Pa", "range"]),
        ({"accumulator.precharge_pressure": float("nan")}, ["accumulator.precharge_pressure", "Pa", "range"]),
        ({"load.mass": "heavy"}, ["load.mass", "kg", "range"]),
        ({"no.such": 1.0}, ["no.such"]),
        # A cross-field rule: the precharge above the supply.
        ({"accumulator.precharge_pressure": 3.0e7}, ["accumulator.precharge_pressure", "supply"]),
    ]:
        with pytest.raises(ValueError) as e:
            p.with_changes(bad)
        for w in words:
            assert w in str(e.value), (bad, str(e.value))
        with pytest.raises(ValueError):
            ha.Params(bad)
    # All or nothing: a good change beside a bad one is not applied either.
    with pytest.raises(ValueError):
        p.with_changes({"load.mass": 180.0, "valve.rated_flow": -1.0})
    assert p.to_dict() == before and p["load.mass"] == 150.0
    assert ha.Params.spec("load.mass")["unit"] == "kg"
    assert "kg" in ha.Params.describe("load.mass") and "load.mass" in ha.Params.__doc__


def test_bad_options_raise_with_their_names():
    for call, word in [
        (lambda: ha.jump(opening=2.0), "valve opening"),
        (lambda: ha.jump(rtol=0.5), "rtol"),
        (lambda: ha.jump(rate_hz=-1.0), "sample rate"),
        (lambda: ha.jump(mode="fly"), "mode"),
        (lambda: ha.jump(mode="target_velocity", target=5.0), "reachable maximum"),
        (lambda: ha.hops(n=0), "n = 0"),
        (lambda: ha.sweep(None, [-1e-5], [1e7]), "volumes"),
        (lambda: ha.optimize_precharge(volume=-1.0), "accumulator.volume"),
        (lambda: ha.Simulation(scenario="run"), "scenario"),
    ]:
        with pytest.raises(ValueError, match=word):
            call()
    sim = ha.Simulation()
    sim.advance_to(0.01, 1.0)
    state = sim.state
    with pytest.raises(ValueError, match="outside"):
        sim.advance_to(0.02, 1.5)
    assert sim.state == state and sim.time == 0.01


def test_params_from_yaml_is_the_node_file(hopper_sim):
    p = ha.Params.from_yaml(str(ha_repo() / "params" / "default.yaml"))
    want = hopper_sim("jump", "--json", "--params-file", str(ha_repo() / "params" / "default.yaml"))
    assert ha.jump(p).to_dict() == want
    with pytest.raises(FileNotFoundError):
        ha.Params.from_yaml("no/such.yaml")


def ha_repo():
    return Path(__file__).resolve().parents[2]
