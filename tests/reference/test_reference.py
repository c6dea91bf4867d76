"""hopper_sim against the independent scipy reference (tests/reference/*_model.py).

Every case runs `target/release/hopper_sim jump|optimize ... --json` with all model
parameters given as `-p NAME:=VALUE`, solves the same jump with the reference, and
compares the results by relative difference |sim - ref|/|ref|. The tolerances are about
10x the agreement measured on 2026-12-24 (scipy 1.17.1, numpy 2.4.6); each says so.
`python tests/reference/test_reference.py` prints the measured differences per case.

hopper_sim runs at tight tolerances (paper model --rtol 1e-12, compressible model
--stiff-rtol 1e-12) so that its own integration error is far below the comparison's.
"""

import functools
import json
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import scipy  # noqa: F401
except ImportError as e:  # no importorskip: the reference is a required test
    raise ImportError(
        f"tests/reference needs scipy ({e}); install the test requirements: "
        ".venv/bin/pip install -r launch_scripts/ros-requirements.txt "
        "-c launch_scripts/ros-constraints.txt"
    ) from e

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: accuracy.py

import compressible_model  # noqa: E402
import paper_model  # noqa: E402
from accuracy import close, plausible, within  # noqa: E402
from params import Params  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SIM = REPO / "target" / "release" / "hopper_sim"
SIM_RTOL = "1e-12"  # --rtol (paper model, DOP853) and --stiff-rtol (compressible, RODAS3)
BAR = 1e5


def run_sim(*args):
    if not SIM.is_file():
        pytest.fail(f"{SIM} is missing: build it with `cargo build --release --bin hopper_sim`")
    cmd = [str(SIM), *args, "--rtol", SIM_RTOL, "--stiff-rtol", SIM_RTOL, "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if out.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip()}")
    return json.loads(out.stdout)


def rel(a, b):
    return abs(a - b) / abs(b)


# --- the reference's results, cached (baselines are shared between cases) --------------


@functools.lru_cache(maxsize=None)
def ref_jump(p: Params):
    if p.compressible:
        return compressible_model.jump(p, rtol=1e-11)
    return paper_model.jump(p, rtol=1e-12)


def ref_report(p: Params):
    """The reference's numbers under hopper_sim's JSON names."""
    r = ref_jump(p)
    base = ref_jump(p.replace(accumulator=False)).kinetic_energy if p.accumulator else r.kinetic_energy
    return {
        "takeoff_velocity": r.takeoff_velocity,
        "kinetic_energy": r.kinetic_energy,
        "separation_time": r.separation_time,
        "separation_position": r.separation_position,
        "accumulator_empty_time": r.accumulator_empty_time,
        "supply_energy": r.supply_energy,
        "friction": r.friction_energy,
        "work_amplification": r.kinetic_energy / base,
        "end_reason": r.end_reason,
    }


def sim_report(p: Params):
    d = run_sim("jump", *p.cli_args())
    out = {k: d[k] for k in ("takeoff_velocity", "kinetic_energy", "separation_time",
                             "separation_position", "accumulator_empty_time", "supply_energy",
                             "work_amplification", "end_reason")}
    out["friction"] = d["energy"]["friction"]
    return out


QUANTITIES = ("takeoff_velocity", "kinetic_energy", "separation_time", "separation_position",
              "accumulator_empty_time", "supply_energy", "friction", "work_amplification")


def differences(p: Params):
    """(relative differences per quantity, sim, ref); end_reason and a missing
    accumulator-empty time must match exactly."""
    sim, ref = sim_report(p), ref_report(p)
    assert sim["end_reason"] == ref["end_reason"], (sim["end_reason"], ref["end_reason"])
    diffs = {}
    for k in QUANTITIES:
        if ref[k] is None or sim[k] is None:
            assert ref[k] is None and sim[k] is None, (k, sim[k], ref[k])
            continue
        diffs[k] = rel(sim[k], ref[k])
    return diffs, sim, ref


PAPER = Params()
COMP = Params(compressible=True)

# (case, parameters, relative tolerance, largest relative difference measured over all the
# quantities); the tolerance is ~10x the measured figure and bounds the largest of them.
JUMP_CASES = [
    # paper model (eq. 1-14), the reference's DOP853 at rtol 1e-12 against hopper_sim's
    # DOP853 at 1e-12
    ("paper_no_accumulator", PAPER.replace(accumulator=False), 6e-13, "5.6e-14"),
    ("paper_40mL_92.3bar", PAPER, 3e-11, "2.7e-12"),
    ("paper_mass_100kg", PAPER.replace(mass=100.0), 1.5e-11, "1.5e-12"),
    ("paper_mass_400kg", PAPER.replace(mass=400.0), 1e-11, "9.3e-13"),
    ("paper_supply_160bar", PAPER.replace(supply_pressure=160 * BAR), 3e-12, "2.3e-13"),
    ("paper_isothermal_gas", PAPER.replace(polytropic_index=1.0), 5e-11, "4.6e-12"),
    # compressible model, Radau at rtol 1e-11 against RODAS3 at 1e-12
    ("compressible", COMP, 4e-11, "3.9e-12"),
    ("compressible_spool", COMP.replace(spool=True), 2e-10, "1.8e-11"),
    ("compressible_throttle", COMP.replace(throttle=True), 3e-11, "2.5e-12"),
    ("compressible_leakage", COMP.replace(leakage=True), 8e-11, "8.0e-12"),
    ("compressible_air", COMP.replace(air_fraction=0.005), 5e-11, "4.2e-12"),
    ("compressible_all", COMP.replace(air_fraction=0.005, spool=True, throttle=True, leakage=True),
     3e-11, "2.2e-12"),
]


@pytest.mark.parametrize("name,p,tol,measured", JUMP_CASES, ids=[c[0] for c in JUMP_CASES])
def test_jump_matches_reference(name, p, tol, measured):
    diffs, sim, ref = differences(p)
    worst = max(diffs, key=diffs.get)
    print(f"{name}: {worst} sim {sim[worst]!r}, ref {ref[worst]!r} (measured {measured})")
    within(f"largest relative difference of the takeoff figures ({worst})", diffs[worst], tol)


def test_paper_numbers():
    """The reference itself reproduces the paper's Section III numbers where the paper's
    numerical model (not its co-simulation) is meant: 0.887 m/s and 78.7 J without
    accumulator, amplification ~1.66-1.69 with 40 mL at 92.3 bar."""
    base = ref_jump(PAPER.replace(accumulator=False))
    # The paper's digits: 0.886806 m/s (1.9e-4 off) and 78.6425 J (0.058 off).
    close("takeoff velocity vs the paper's 0.887 m/s", base.takeoff_velocity, 0.887, 0.0005 / 0.887)
    close("kinetic energy vs the paper's 78.7 J", base.kinetic_energy, 78.7, 0.1 / 78.7)
    assert base.end_reason == "stroke_end"
    r = ref_report(PAPER)
    plausible("amplification in the paper's range", r["work_amplification"], 1.66, 1.69)
    # The accumulator empties as the load separates: chamber A cavitating is held at 0
    # in F, so the load separates at once (measured difference 0; was abs 1e-12).
    assert r["accumulator_empty_time"] == r["separation_time"]


# --- optimal precharge ---------------------------------------------------------------

# (volume, tolerance on the optimal precharge (Pa), on its kinetic energy and amplification)
# hopper_sim's golden-section search stops at a 0.01 bar bracket; at the optimum
# dE/dP0 = 0, so its precharge is only good to about that, while the energy there is
# second-order in the precharge error (dE ~ 1.3e-14 * dP^2 here). Where the search ends in
# its bracket is fixed for each volume: each bound is ~10x the measured, the precharge's
# at most the bracket's 1e3 Pa.
OPT_CASES = [
    (10e-6, 200.0, 5e-11, "dP 19 Pa, dE 5.0e-12"),
    (20e-6, 1e3, 2e-9, "dP 113 Pa, dE 1.6e-10"),
    (40e-6, 700.0, 7e-10, "dP 67 Pa, dE 6.1e-11"),
    (80e-6, 100.0, 2e-11, "dP 9 Pa, dE 1.8e-12"),
]


@functools.lru_cache(maxsize=None)
def ref_optimum(volume):
    return paper_model.optimal_precharge(PAPER, volume)


def optimum_differences(volume):
    d = run_sim("optimize", "--volume", repr(volume), *PAPER.cli_args())
    p0, e = ref_optimum(volume)
    base = ref_jump(PAPER.replace(accumulator=False)).kinetic_energy
    return {
        "optimal_precharge_pa": abs(d["optimal_precharge"] - p0),
        "kinetic_energy": rel(d["kinetic_energy"], e),
        "work_amplification": rel(d["work_amplification"], e / base),
    }, d, (p0, e)


@pytest.mark.parametrize("volume,tol_p,tol_e,measured", OPT_CASES,
                         ids=[f"{round(c[0] * 1e6)}mL" for c in OPT_CASES])
def test_optimal_precharge_matches_reference(volume, tol_p, tol_e, measured):
    diffs, d, (p0, e) = optimum_differences(volume)
    print(f"{volume * 1e6:.0f} mL: sim {d['optimal_precharge']!r} Pa, ref {p0!r} Pa (measured {measured})")
    within("optimal precharge off the reference, over 1 Pa", diffs["optimal_precharge_pa"], tol_p)
    within("kinetic energy at the optimum, relative", diffs["kinetic_energy"], tol_e)
    within("amplification at the optimum, relative", diffs["work_amplification"], tol_e)


if __name__ == "__main__":  # the measured agreement, for the README table and the tolerances
    for name, p, tol, _ in JUMP_CASES:
        diffs, sim, ref = differences(p)
        worst = max(diffs, key=diffs.get)
        print(f"{name:24s} max {diffs[worst]:.1e} ({worst}) tol {tol:g}")
        print("    " + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items()))
    for volume, tol_p, tol_e, _ in OPT_CASES:
        diffs, d, (p0, e) = optimum_differences(volume)
        print(f"optimum {volume * 1e6:.0f} mL: sim {d['optimal_precharge'] / BAR:.4f} bar, "
              f"ref {p0 / BAR:.4f} bar, dP {diffs['optimal_precharge_pa']:.1f} Pa, "
              f"dE {diffs['kinetic_energy']:.1e}, dA {diffs['work_amplification']:.1e}")
