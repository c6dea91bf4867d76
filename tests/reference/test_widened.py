"""hopper_sim against the independent references beyond the paper's horizontal jump.

Cases: the vertical hopping leg at paper fidelity (3 hops at full effort, with a 30 mm
target height, with a partial reversed valve opening in flight), the horizontal jump with
the target-velocity cutoff, a tank pressure above zero, and the compressible model with
the gas heat exchange and the seal friction, each alone and together (paper_leg.py,
compressible_model.py). Each case runs at hopper_sim's defaults (--rtol 1e-10,
--stiff-rtol 1e-7: what users run) and at tight tolerances (1e-12), and is compared on
  events   the located event times (kinds in order must be equal),
  takeoff  takeoff velocity, extension/position, kinetic energy, gas energy, reason,
  apex     apex height (vertical), landing: touchdown velocity, bottom extension,
           energy recovered, peak landing force,
  peaks    peak power and chamber / gas pressures,
  energy   supply energy (per hop and run), viscous friction, gas heat, seal friction,
  trace    the --csv trace sample by sample (every column both produce), as the largest
           |sim - ref| over a scale (stroke, q_n/A_p, p_s, V0, p_s*A_p, p_s*q_n, q_n).
Scalars are relative differences (absolute where the reference is 0). The references run
at rtol 1e-12 (DOP853) and 1e-11 (Radau). Each bound is ~10x the figure measured
2026-12 (scipy 1.17.1) given beside it; `python tests/reference/test_widened.py` prints
the measured figures.

Not reachable from hopper_sim: a partial forward valve opening (jump and hop open the
valve fully, u = 1; only the node's ~/valve_command with control.source external sets
one). The partial opening covered here is the reversed flight opening
leg.reposition_opening = 0.5 (u = -0.5, P->B and A->T).
"""

import csv
import functools
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: accuracy.py

from accuracy import within  # noqa: E402
from compressible_model import CompressibleModel  # noqa: E402
from paper_leg import PaperLeg  # noqa: E402
from params import Params  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SIM = REPO / "target" / "release" / "hopper_sim"
TOLS = {"default": [], "tight": ["--rtol", "1e-12", "--stiff-rtol", "1e-12"]}

PAPER = Params()
COMP = Params(compressible=True)

# name -> (hopper_sim command and options, Params, reference factory)
CASES = {
    "hop_max_effort_3": (["hop", "--hops", "3"], PAPER,
                         lambda p: PaperLeg(p, vertical=True, hops=3)),
    "hop_height_30mm_3": (["hop", "--hops", "3", "--height", "30mm"], PAPER,
                          lambda p: PaperLeg(p, vertical=True, hops=3, target_height=0.03)),
    "hop_reversed_half_opening_3": (["hop", "--hops", "3", "-p", "leg.reposition_opening:=0.5"], PAPER,
                                    lambda p: PaperLeg(p, vertical=True, hops=3, reposition_opening=0.5)),
    "jump_velocity_1.0": (["jump", "--velocity", "1.0"], PAPER,
                          lambda p: PaperLeg(p, target_velocity=1.0)),
    "jump_tank_5bar": (["jump"], PAPER.replace(tank_pressure=5e5), lambda p: PaperLeg(p)),
    # A partly open valve through the push (--opening): both metering edges at u.
    "jump_opening_0.5": (["jump", "--opening", "0.5"], PAPER,
                         lambda p: PaperLeg(p, push_opening=0.5)),
    "hop_opening_0.7_3": (["hop", "--hops", "3", "--opening", "0.7"], PAPER,
                          lambda p: PaperLeg(p, vertical=True, hops=3, push_opening=0.7)),
    "hop_tank_5bar_velocity_0.9_3": (["hop", "--hops", "3", "--velocity", "0.9"],
                                     PAPER.replace(tank_pressure=5e5),
                                     lambda p: PaperLeg(p, vertical=True, hops=3, target_velocity=0.9)),
    # Hop 2 ends at the stroke end with the gas above alpha*p_s: in flight the piston
    # rests on its outer stop while chamber A drains, then retracts (the stroke end is a
    # hard stop in every phase).
    "hop_stroke_stop_250kg_2": (["hop", "--hops", "2"],
                                PAPER.replace(mass=250.0, volume=60e-6, precharge=110e5),
                                lambda p: PaperLeg(p, vertical=True, hops=2)),
    "compressible_tank_5bar": (["jump"], COMP.replace(tank_pressure=5e5), CompressibleModel),
    "compressible_heat_0.5s": (["jump"], COMP.replace(thermal_time_constant=0.5), CompressibleModel),
    "compressible_seal_50N_25N": (["jump"], COMP.replace(coulomb_friction=50.0, stribeck_friction=25.0),
                                  CompressibleModel),
    "compressible_heat_and_seal": (["jump"], COMP.replace(thermal_time_constant=0.5, coulomb_friction=50.0,
                                                          stribeck_friction=25.0), CompressibleModel),
}

# (case, tolerance) -> {category: bound}: ~10x the measured figure, rounded up.
BOUNDS = {
    # measured 2026-12-24: events 1.0e-10 (hop 2 push_start_time), takeoff 2.9e-10 (hop 3
    #  gas_energy_at_takeoff), apex 1.4e-10 (hop 1 landing_energy_recovered), peaks 4.7e-10 (hop 3
    #  peak_power), energy 2.4e-10 (run friction), trace 5.9e-09 (power_W)
    ('hop_max_effort_3', 'default'): dict(events=2e-9, takeoff=3e-9, apex=2e-9, peaks=5e-9, energy=3e-9, trace=6e-8),
    # measured 2026-12-24: events 3.5e-12 (hop 1 takeoff_time), takeoff 7.2e-12 (hop 3
    #  gas_energy_at_takeoff), apex 7.3e-12 (hop 1 landing_energy_recovered), peaks 4.4e-11 (hop 3
    #  peak_power), energy 6.0e-12 (hop 1 supply_energy), trace 7.8e-11 (velocity_m_per_s)
    ('hop_max_effort_3', 'tight'): dict(events=4e-11, takeoff=8e-11, apex=8e-11, peaks=5e-10, energy=6e-11, trace=8e-10),
    # measured 2026-12: events 2.9e-11 (hop 3 takeoff_time), takeoff 5.9e-10 (hop 3
    #  takeoff_extension), apex 8.0e-10 (hop 3 landing_bottom_extension), peaks 9.8e-11 (hop 3
    #  peak_power), energy 1.8e-09 (hop 3 supply_energy), trace 1.6e-09 (q_valve_m3_per_s)
    ('hop_height_30mm_3', 'default'): dict(events=3e-10, takeoff=6e-9, apex=8e-9, peaks=1e-9, energy=2e-8, trace=2e-8),
    # measured 2026-12: events 1.3e-12 (hop 1 touchdown_time), takeoff 1.1e-11 (hop 2
    #  takeoff_extension), apex 1.5e-11 (hop 2 landing_bottom_extension), peaks 4.8e-12 (hop 2
    #  peak_power), energy 7.3e-12 (hop 3 supply_energy), trace 2.6e-11 (power_W)
    ('hop_height_30mm_3', 'tight'): dict(events=2e-11, takeoff=2e-10, apex=2e-10, peaks=5e-11, energy=8e-11, trace=3e-10),
    # measured 2026-12-24: events 1.0e-10 (hop 2 push_start_time), takeoff 2.9e-10 (hop 3
    #  gas_energy_at_takeoff), apex 1.4e-10 (hop 1 landing_energy_recovered), peaks 1.2e-09 (hop 3
    #  peak_power), energy 2.5e-10 (run friction), trace 5.9e-09 (power_W)
    ('hop_reversed_half_opening_3', 'default'): dict(events=2e-9, takeoff=3e-9, apex=2e-9, peaks=2e-8, energy=3e-9, trace=6e-8),
    # measured 2026-12-24: events 3.5e-12 (hop 1 takeoff_time), takeoff 5.7e-12 (hop 2
    #  gas_energy_at_takeoff), apex 7.3e-12 (hop 1 landing_energy_recovered), peaks 1.3e-11 (hop 3
    #  peak_power), energy 6.0e-12 (hop 1 supply_energy), trace 8.2e-11 (velocity_m_per_s)
    ('hop_reversed_half_opening_3', 'tight'): dict(events=4e-11, takeoff=6e-11, apex=8e-11, peaks=2e-10, energy=6e-11, trace=9e-10),
    # measured 2026-12: events 1.5e-12 (separation_time), takeoff 1.5e-11 (separation_position),
    #  peaks 1.1e-11 (peak_power), energy 6.8e-12 (supply_energy), trace 4.5e-10
    #  (velocity_m_per_s)
    ('jump_velocity_1.0', 'default'): dict(events=2e-11, takeoff=2e-10, peaks=2e-10, energy=7e-11, trace=5e-9),
    # measured 2026-12: events 2.3e-13 (separation_time), takeoff 5.7e-13 (separation_position),
    #  peaks 4.7e-13 (peak_power), energy 2.8e-13 (supply_energy), trace 4.0e-12
    #  (velocity_m_per_s)
    ('jump_velocity_1.0', 'tight'): dict(events=3e-12, takeoff=6e-12, peaks=5e-12, energy=3e-12, trace=4e-11),
    # measured 2026-12: events 5.1e-11 (separation_time), takeoff 6.2e-11 (kinetic_energy), peaks
    #  5.9e-11 (peak_chamber_b_pressure), energy 5.7e-11 (supply_energy), trace 4.0e-10
    #  (velocity_m_per_s)
    ('jump_tank_5bar', 'default'): dict(events=6e-10, takeoff=7e-10, peaks=6e-10, energy=6e-10, trace=4e-9),
    # measured 2026-12: events 3.7e-13 (separation_time), takeoff 4.2e-13 (kinetic_energy), peaks
    #  1.7e-12 (peak_power), energy 4.2e-13 (supply_energy), trace 4.4e-12 (velocity_m_per_s)
    ('jump_tank_5bar', 'tight'): dict(events=4e-12, takeoff=5e-12, peaks=2e-11, energy=5e-12, trace=5e-11),
    # measured 2026-12-24: events 1.6e-11 (separation_time), takeoff 2.7e-11 (kinetic_energy),
    #  peaks 2.7e-11 (peak_chamber_b_pressure), energy 2.1e-11 (friction), trace 3.9e-10 (p_b_Pa)
    ('jump_opening_0.5', 'default'): dict(events=2e-10, takeoff=3e-10, peaks=3e-10, energy=3e-10, trace=4e-9),
    # measured 2026-12-24: events 5.6e-13 (separation_time), takeoff 1.3e-12 (kinetic_energy),
    #  peaks 5.0e-12 (peak_power), energy 5.9e-13 (supply_energy), trace 7.7e-12 (p_b_Pa)
    ('jump_opening_0.5', 'tight'): dict(events=6e-12, takeoff=2e-11, peaks=5e-11, energy=6e-12, trace=8e-11),
    # measured 2026-12-24: events 2.9e-10 (hop 1 takeoff_time), takeoff 3.9e-09 (hop 2
    #  gas_energy_at_takeoff), apex 4.1e-10 (hop 1 landing_energy_recovered), peaks 1.5e-10 (hop 2
    #  peak_chamber_a_pressure), energy 5.7e-10 (run friction), trace 8.5e-09 (power_W)
    ('hop_opening_0.7_3', 'default'): dict(events=3e-9, takeoff=4e-8, apex=5e-9, peaks=2e-9, energy=6e-9, trace=9e-8),
    # measured 2026-12-24: events 1.3e-12 (hop 2 push_start_time), takeoff 7.4e-12 (hop 3
    #  gas_energy_at_takeoff), apex 6.1e-12 (hop 1 landing_energy_recovered), peaks 1.0e-11 (hop 1
    #  peak_chamber_b_pressure), energy 1.0e-12 (hop 1 supply_energy), trace 4.1e-11
    #  (velocity_m_per_s)
    ('hop_opening_0.7_3', 'tight'): dict(events=2e-11, takeoff=8e-11, apex=7e-11, peaks=1e-10, energy=2e-11, trace=5e-10),
    # measured 2026-12: events 7.4e-10 (hop 1 takeoff_time), takeoff 1.5e-09 (hop 1
    #  takeoff_extension), apex 2.2e-09 (hop 1 landing_bottom_extension), peaks 2.8e-10 (hop 1
    #  peak_power), energy 9.8e-10 (run friction), trace 6.2e-09 (q_valve_m3_per_s)
    ('hop_tank_5bar_velocity_0.9_3', 'default'): dict(events=8e-9, takeoff=2e-8, apex=3e-8, peaks=3e-9, energy=1e-8, trace=7e-8),
    # measured 2026-12: events 1.1e-11 (hop 1 takeoff_time), takeoff 2.2e-11 (hop 1
    #  takeoff_extension), apex 3.7e-11 (hop 1 landing_bottom_extension), peaks 4.8e-12 (hop 1
    #  peak_chamber_a_pressure), energy 1.2e-11 (hop 1 supply_energy), trace 4.4e-11 (power_W)
    ('hop_tank_5bar_velocity_0.9_3', 'tight'): dict(events=2e-10, takeoff=3e-10, apex=4e-10, peaks=5e-11, energy=2e-10, trace=5e-10),
    # measured 2026-12-24: events 1.6e-10 (hop 1 takeoff_time), takeoff 2.5e-10 (hop 2
    #  kinetic_energy), apex 6.2e-10 (hop 1 landing_energy_recovered), peaks 2.0e-10 (hop 1
    #  peak_chamber_a_pressure), energy 2.9e-10 (hop 1 supply_energy), trace 2.8e-09 (velocity_m_per_s)
    ('hop_stroke_stop_250kg_2', 'default'): dict(events=2e-9, takeoff=3e-9, apex=7e-9, peaks=2e-9, energy=3e-9, trace=3e-8),
    # measured 2026-12-24: events 1.3e-12 (hop 1 takeoff_time), takeoff 5.5e-12 (hop 2
    #  gas_energy_at_takeoff), apex 2.8e-12 (hop 2 landing_energy_recovered), peaks 3.0e-12 (hop 1
    #  peak_power), energy 2.8e-12 (hop 2 supply_energy), trace 2.0e-11 (velocity_m_per_s)
    ('hop_stroke_stop_250kg_2', 'tight'): dict(events=2e-11, takeoff=6e-11, apex=3e-11, peaks=3e-11, energy=3e-11, trace=2e-10),
    # measured 2026-12: events 5.8e-08 (separation), takeoff 1.0e-07 (kinetic_energy), peaks
    #  1.4e-07 (peak_power), energy 6.5e-08 (supply_energy), trace 5.8e-06 (p_b_Pa)
    ('compressible_tank_5bar', 'default'): dict(events=6e-7, takeoff=2e-6, peaks=2e-6, energy=7e-7, trace=6e-5),
    # measured 2026-12: events 1.9e-12 (accumulator_charging), takeoff 4.7e-12
    #  (separation_position), peaks 2.6e-12 (peak_chamber_b_pressure), energy 5.8e-13 (friction),
    #  trace 6.8e-12 (power_W)
    ('compressible_tank_5bar', 'tight'): dict(events=2e-11, takeoff=5e-11, peaks=3e-11, energy=6e-12, trace=7e-11),
    # measured 2026-12: events 5.2e-08 (separation), takeoff 1.0e-07 (kinetic_energy), peaks
    #  1.8e-07 (peak_chamber_b_pressure), energy 5.9e-08 (supply_energy), trace 5.7e-06 (p_b_Pa)
    ('compressible_heat_0.5s', 'default'): dict(events=6e-7, takeoff=2e-6, peaks=2e-6, energy=6e-7, trace=6e-5),
    # measured 2026-12: events 1.5e-12 (accumulator_empty), takeoff 3.4e-12 (separation_position),
    #  peaks 3.0e-12 (peak_chamber_b_pressure), energy 2.5e-12 (friction), trace 5.2e-11 (power_W)
    ('compressible_heat_0.5s', 'tight'): dict(events=2e-11, takeoff=4e-11, peaks=3e-11, energy=3e-11, trace=6e-10),
    # measured 2026-12: events 1.2e-07 (separation), takeoff 1.4e-07 (kinetic_energy), peaks
    #  1.9e-07 (peak_power), energy 1.9e-07 (seal_friction), trace 4.1e-06 (power_W)
    ('compressible_seal_50N_25N', 'default'): dict(events=2e-6, takeoff=2e-6, peaks=2e-6, energy=2e-6, trace=5e-5),
    # measured 2026-12: events 1.1e-12 (accumulator_empty), takeoff 8.4e-12 (separation_position),
    #  peaks 2.1e-12 (peak_power), energy 2.3e-12 (friction), trace 3.7e-11 (power_W)
    ('compressible_seal_50N_25N', 'tight'): dict(events=2e-11, takeoff=9e-11, peaks=3e-11, energy=3e-11, trace=4e-10),
    # measured 2026-12: events 1.1e-07 (separation), takeoff 1.4e-07 (kinetic_energy), peaks
    #  1.8e-07 (peak_power), energy 1.6e-07 (seal_friction), trace 3.7e-06 (power_W)
    ('compressible_heat_and_seal', 'default'): dict(events=2e-6, takeoff=2e-6, peaks=2e-6, energy=2e-6, trace=4e-5),
    # measured 2026-12: events 1.6e-12 (separation), takeoff 9.4e-12 (separation_position), peaks
    #  2.1e-12 (peak_power), energy 5.1e-12 (gas_heat), trace 5.8e-11 (power_W)
    ('compressible_heat_and_seal', 'tight'): dict(events=2e-11, takeoff=1e-10, peaks=3e-11, energy=6e-11, trace=6e-10),
}


def run_sim(args, p, tol, csv_path=None):
    if not SIM.is_file():
        pytest.fail(f"{SIM} is missing: build it with `cargo build --release --bin hopper_sim`")
    cmd = [str(SIM), *args, *p.cli_args(), *TOLS[tol]]
    cmd += ["--csv", str(csv_path)] if csv_path else ["--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if out.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip()}")
    if csv_path:
        with open(csv_path) as f:
            return list(csv.DictReader(f))
    return json.loads(out.stdout)


@functools.lru_cache(maxsize=None)
def reference(name):
    args, p, make = CASES[name]
    model = make(p)
    if isinstance(model, CompressibleModel):
        model.result = model.jump(rtol=1e-11)
        model.peak_values = model.peaks()
    else:
        model.run()
    return model


def rel(sim, ref):
    if ref == 0.0:
        return abs(sim)
    return abs(sim - ref) / abs(ref)


class Worst:
    """Largest difference per category, with the quantity that has it."""

    def __init__(self):
        self.by = {}

    def add(self, category, quantity, err):
        if category not in self.by or err > self.by[category][0]:
            self.by[category] = (err, quantity)


HOP_FIELDS = {
    "events": ("push_start_time", "takeoff_time", "apex_time", "touchdown_time"),
    "takeoff": ("takeoff_velocity", "takeoff_extension", "takeoff_height", "kinetic_energy",
                "gas_energy_at_takeoff"),
    "apex": ("apex_height", "touchdown_velocity", "landing_bottom_extension",
             "landing_energy_recovered", "peak_landing_force"),
    "peaks": ("peak_power", "peak_chamber_a_pressure", "peak_chamber_b_pressure", "peak_gas_pressure"),
    "energy": ("supply_energy",),
}
PEAKS = HOP_FIELDS["peaks"]


def compare_scalars(name, d, w):
    ref = reference(name)
    if isinstance(ref, PaperLeg) and "hops" in d:
        assert len(d["hops"]) == len(ref.hops_result), (len(d["hops"]), len(ref.hops_result))
        for s, h in zip(d["hops"], ref.hops_result):
            assert s["takeoff_reason"] == h["takeoff_reason"], (h["index"], s["takeoff_reason"], h["takeoff_reason"])
            for cat, keys in HOP_FIELDS.items():
                for k in keys:
                    w.add(cat, f"hop {h['index']} {k}", rel(s[k], h[k]))
        w.add("events", "end_time", rel(d["end_time"], ref.end_time))
        w.add("energy", "run supply", rel(d["energy"]["supply"], ref.supply_energy()))
        w.add("energy", "run friction", rel(d["energy"]["friction"], ref.friction_energy()))
        return
    if isinstance(ref, PaperLeg):
        h = ref.hops_result[0]
        assert d["end_reason"] == h["takeoff_reason"], (d["end_reason"], h["takeoff_reason"])
        w.add("events", "separation_time", rel(d["separation_time"], h["takeoff_time"]))
        for k, hk in (("takeoff_velocity", "takeoff_velocity"), ("separation_position", "takeoff_extension"),
                      ("kinetic_energy", "kinetic_energy")):
            w.add("takeoff", k, rel(d[k], h[hk]))
        for k in PEAKS:
            w.add("peaks", k, rel(d[k], h[k]))
        w.add("energy", "supply_energy", rel(d["supply_energy"], h["supply_energy"]))
        if "events" in d:  # full effort: the located events, and the friction energy
            kinds = [e["kind"] for e in d["events"]]
            assert kinds == [k for k, _ in ref.events], (kinds, ref.events)
            for e, (k, t) in zip(d["events"], ref.events):
                w.add("events", k, rel(e["time"], t))
            w.add("energy", "friction", rel(d["energy"]["friction"], ref.friction_energy()))
        return
    r = ref.result
    assert d["end_reason"] == r.end_reason, (d["end_reason"], r.end_reason)
    kinds = [e["kind"] for e in d["events"]]
    assert kinds == [k for k, _ in r.events], (kinds, r.events)
    for e, (k, t) in zip(d["events"], r.events):
        w.add("events", k, rel(e["time"], t))
    w.add("events", "accumulator_empty_time", rel(d["accumulator_empty_time"], r.accumulator_empty_time))
    w.add("takeoff", "takeoff_velocity", rel(d["takeoff_velocity"], r.takeoff_velocity))
    w.add("takeoff", "separation_position", rel(d["separation_position"], r.separation_position))
    w.add("takeoff", "kinetic_energy", rel(d["kinetic_energy"], r.kinetic_energy))
    for k in PEAKS:
        w.add("peaks", k, rel(d[k], ref.peak_values[k]))
    en = ref.energies()
    w.add("energy", "supply_energy", rel(d["supply_energy"], r.supply_energy))
    for k in ("friction", "gas_heat", "seal_friction"):
        w.add("energy", k, rel(d["energy"][k], en[k]))


def trace_scales(p):
    area = math.pi * p.piston_diameter**2 / 4.0
    return {"position_m": p.stroke, "height_m": p.stroke, "velocity_m_per_s": p.rated_flow / area,
            "body_velocity_m_per_s": p.rated_flow / area, "p_a_Pa": p.supply_pressure,
            "p_b_Pa": p.supply_pressure, "p_gas_Pa": p.supply_pressure, "gas_volume_m3": p.volume,
            "force_N": p.supply_pressure * area, "power_W": p.supply_pressure * p.rated_flow,
            "q_valve_m3_per_s": p.rated_flow, "valve_opening": 1.0}


def compare_trace(name, rows, w):
    ref = reference(name)
    p = CASES[name][1]
    scales = trace_scales(p)
    for row in rows:
        s = ref.sample(float(row["time_s"]))
        if "phase" in row and "phase" in s:
            assert row["phase"] == s["phase"], (row["time_s"], row["phase"], s["phase"])
        for k, v in s.items():
            if k in scales and k in row:
                w.add("trace", k, abs(float(row[k]) - v) / scales[k])


def measure(name, tol):
    args, p, _ = CASES[name]
    w = Worst()
    compare_scalars(name, run_sim(args, p, tol), w)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trace.csv"
        compare_trace(name, run_sim(args, p, tol, path), w)
    return w.by


@pytest.mark.parametrize("name,tol", sorted(BOUNDS), ids=[f"{n}-{t}" for n, t in sorted(BOUNDS)])
def test_matches_reference(name, tol):
    got = measure(name, tol)
    bounds = BOUNDS[(name, tol)]
    print(f"{name} at {tol} tolerances: " + ", ".join(f"{c} {e:.2e} ({q})" for c, (e, q) in got.items()))
    # Every category measured has its bound, and every bound is used.
    assert sorted(got) == sorted(bounds), (sorted(got), sorted(bounds))
    for c, (e, q) in got.items():
        within(f"{c}: largest difference ({q})", e, bounds[c])


if __name__ == "__main__":  # the measured figures, for BOUNDS and the README
    for name in CASES:
        for tol in TOLS:
            got = measure(name, tol)
            print(f"{name:32s} {tol:7s} " + ", ".join(f"{c} {e:.1e} ({q})" for c, (e, q) in got.items()))
