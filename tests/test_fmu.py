"""The actuator as an FMI 3.0 co-simulation FMU (target/fmu/, built by
launch_scripts/build_fmu.sh), checked by a client nobody here wrote: FMPy validates both
variants against the FMI 3.0 schema it ships, simulates variant 1's jump at two
communication steps against `hopper_sim jump`, couples variant 2 to a mass with the
docs/fmu.md's example (and sees x follow the stroke, a stroke below the leg's landing extension
taken, positions just outside the stroke meet the end stop), rolls back with getFMUState/setFMUState, replays a serialized state, and sees bad
input refused with fmi3Error and a logged reason."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from accuracy import close, close_over, plausible, within
from conftest import REPO, require, sim_jump

fmpy = require("fmpy")

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback  # noqa: E402
from fmpy.fmi3 import fmi3Error, fmi3Warning  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

FMU_DIR = Path(os.environ.get("HOPPER_FMU_DIR", REPO / "target" / "fmu"))
LOAD = FMU_DIR / "HopperActuator.fmu"
FORCE = FMU_DIR / "HopperActuatorForce.fmu"

# The paper's load (Table II): 200 kg, B = 1000 N/(m/s).
MASS, B = 200.0, 1000.0


def fmu_path(p):
    assert p.exists(), f"{p} missing: bash launch_scripts/build_fmu.sh"
    return str(p)


class Opened:
    """One instance through FMPy's low-level FMI 3.0 API, its log messages collected."""

    def __init__(self, path, name="test"):
        self.path = path
        self.md = read_model_description(fmu_path(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log = []

        def on_log(env, status, category, message):
            self.log.append((status, category.decode(), message.decode()))

        self._cb = fmi3LogMessageCallback(on_log)  # kept alive while the FMU may call it
        self.fmu = FMU3Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(loggingOn=False, logMessage=self._cb)

    def start(self, **params):
        for k, v in params.items():
            self.set(k, v)
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        return self

    def set(self, name, value):
        if isinstance(value, bool):
            self.fmu.setBoolean([self.vr[name]], [value])
        else:
            self.fmu.setFloat64([self.vr[name]], [float(value)])

    def get(self, *names):
        return self.fmu.getFloat64([self.vr[n] for n in names])

    def close(self):
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.mark.parametrize("path", [LOAD, FORCE], ids=["load", "force"])
def test_fmpy_validates_the_fmu(path):
    assert validate_fmu(fmu_path(path)) == []
    md = read_model_description(fmu_path(path))
    assert md.fmiVersion == "3.0"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    by_name = {v.name: v for v in md.modelVariables}
    # Every parameter carries the parameter table's unit and range.
    p0 = by_name["accumulator.precharge_pressure"]
    assert p0.unit == "Pa" and float(p0.min) == 1e4 and float(p0.max) == 1e8
    # The switches that change the state vector are structural parameters, fixed after
    # initialization (FMI 3.0: structuralParameter with variability fixed, initial exact),
    # in both variants; the effects' values are ordinary parameters.
    switches = ["accumulator.enabled", "fidelity.compressibility.enabled",
                "fidelity.spool.enabled", "fidelity.accumulator_throttle.enabled",
                "fidelity.leakage.enabled"]
    for name in switches:
        v = by_name[name]
        assert (v.causality, v.variability, v.initial, v.type) == \
            ("structuralParameter", "fixed", "exact", "Boolean"), name
    structural = {v.name for v in md.modelVariables if v.causality == "structuralParameter"}
    assert structural == set(switches)
    assert by_name["fidelity.spool.natural_frequency"].causality == "parameter"
    assert by_name["fidelity.compressibility.bulk_modulus"].unit == "Pa"
    units = {u.name for u in md.unitDefinitions}
    assert {"Pa", "m", "m/s", "N", "m^3/s"} <= units


JUMP_OUTPUTS = ["takeoff_velocity", "takeoff_kinetic_energy", "takeoff_time", "energy.supply",
                "energy.residual", "pushing"]


# (accumulator, communication step) -> relative bounds against `hopper_sim jump`, ~10x the
# measured differences (DOP853 in the FMU stops at each communication point):
#   40 mL:     velocity 2.5e-11 / 2.5e-11, kinetic energy 5.1e-11 / 4.9e-11, time 3.7e-11 /
#              3.4e-11, supply energy 4.1e-11 / 3.8e-11, residual 4.9e-13 / 1.8e-13 (0.1 / 5 ms);
#   no accumulator: velocity 4.0e-12, kinetic energy 8.0e-12, time 7.6e-13 / 4.9e-14,
#              supply energy 1.1e-12 / 2.2e-16, residual 4.4e-16 / 1.3e-12.
FMU_JUMP_TOL = {
    (True, 1e-4): dict(velocity=2.5e-10, energy=5e-10, time=4e-10, supply=4e-10, residual=5e-12),
    (True, 5e-3): dict(velocity=2.5e-10, energy=5e-10, time=4e-10, supply=4e-10, residual=5e-12),
    (False, 1e-4): dict(velocity=4e-11, energy=8e-11, time=8e-12, supply=1e-11, residual=5e-15),
    (False, 5e-3): dict(velocity=4e-11, energy=8e-11, time=5e-13, supply=2e-15, residual=1.2e-11),
}


@pytest.mark.parametrize("accumulator", [True, False], ids=["40mL", "no_accumulator"])
@pytest.mark.parametrize("step", [1e-4, 5e-3], ids=["0.1ms", "5ms"])
def test_simulate_fmu_gives_hopper_sims_jump(accumulator, step):
    ref = sim_jump() if accumulator else sim_jump("--no-accumulator")
    r = simulate_fmu(
        fmu_path(LOAD),
        stop_time=0.15,
        output_interval=step,
        start_values={"u": 1.0, "accumulator.enabled": accumulator},
        output=JUMP_OUTPUTS,
    )
    end = r[-1]
    assert not end["pushing"]
    # The separation is located inside doStep: the communication step does not enter
    # beyond the integration error (FMU_JUMP_TOL; 2.9e-11 / 2.8e-11 m/s at 0.1 / 5 ms with
    # the accumulator).
    tol = FMU_JUMP_TOL[(accumulator, step)]
    close("takeoff velocity vs hopper_sim", end["takeoff_velocity"], ref["takeoff_velocity"], tol["velocity"])
    close("takeoff kinetic energy vs hopper_sim", end["takeoff_kinetic_energy"], ref["kinetic_energy"], tol["energy"])
    close("takeoff time vs hopper_sim", end["takeoff_time"], ref["separation_time"], tol["time"])
    close("supply energy vs hopper_sim", end["energy.supply"], ref["supply_energy"], tol["supply"])
    within("energy residual over the supply energy", abs(end["energy.residual"]) / ref["supply_energy"],
           tol["residual"])
    # Before the separation the load is pushed and the takeoff outputs are 0.
    before = r[r["time"] < ref["separation_time"] - step]
    assert before["pushing"].all() and (before["takeoff_velocity"] == 0).all()


@pytest.mark.parametrize("step", [1e-3, 5e-3], ids=["1ms", "5ms"])
def test_compressible_model_through_the_fmu_gives_hopper_sims_jump(step):
    # A fidelity switch (a structural parameter) selects the compressible model, RODAS3 at
    # stiff_rtol 1e-7: the communication steps clip its steps, which moves the result below
    # the level of that tolerance (tests/engine.rs). Measured 5.7e-9 and 1.0e-9 relative on
    # the takeoff velocity at 1 / 5 ms, 5.3e-9 and 1.4e-9 on the takeoff time.
    ref = sim_jump("-p", "fidelity.compressibility.enabled:=true")
    r = simulate_fmu(
        fmu_path(LOAD),
        stop_time=0.15,
        output_interval=step,
        start_values={"fidelity.compressibility.enabled": True},
        output=JUMP_OUTPUTS,
    )
    end = r[-1]
    assert not end["pushing"]
    tol = {1e-3: 6e-8, 5e-3: 1.5e-8}[step]
    close("takeoff velocity vs hopper_sim", end["takeoff_velocity"], ref["takeoff_velocity"], tol)
    close("takeoff time vs hopper_sim", end["takeoff_time"], ref["separation_time"], tol)
    # Oil compressibility: not the paper model's jump.
    moved = abs(end["takeoff_velocity"] - sim_jump()["takeoff_velocity"])
    plausible("takeoff velocity moved from the paper model's (m/s)", moved, 1e-4, float("inf"))


def sim_args(params):
    """`hopper_sim jump` flags for FMU start values."""
    args = []
    for k, v in params.items():
        args += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    return args


COMPRESSIBLE = {"fidelity.compressibility.enabled": True}
# Every fidelity switch on, with entrained air; and the compressible model's other effects.
ALL_SWITCHES = dict(COMPRESSIBLE, **{
    "fidelity.spool.enabled": True,
    "fidelity.accumulator_throttle.enabled": True,
    "fidelity.leakage.enabled": True,
    "fidelity.compressibility.air_fraction": 0.005,
})
SEAL_AND_HEAT = dict(COMPRESSIBLE, **{
    "cylinder.coulomb_friction": 100.0,
    "accumulator.thermal_time_constant": 1.0,
})


# Relative bounds on the takeoff velocity, takeoff time and supply energy per switch, about
# 10x the measured (at most 1e-6): spool 9.5e-8, 6.2e-8, 2.4e-7; inlet throttle 4.7e-8,
# 1.4e-7, 1.4e-7; leakage 5.3e-9, 3.6e-9, 5.6e-9.
SWITCH_TOL = {
    "fidelity.spool.enabled": (1e-6, 6e-7, 1e-6),
    "fidelity.accumulator_throttle.enabled": (5e-7, 1e-6, 1e-6),
    "fidelity.leakage.enabled": (5e-8, 4e-8, 6e-8),
}


@pytest.mark.parametrize("switch", ["fidelity.spool.enabled",
                                    "fidelity.accumulator_throttle.enabled",
                                    "fidelity.leakage.enabled"])
def test_each_fidelity_switch_through_the_fmu_gives_hopper_sims_jump(switch):
    # Each switch (with the compressibility it needs) at 1 ms steps, relative to hopper_sim
    # (SWITCH_TOL).
    params = dict(COMPRESSIBLE, **{switch: True})
    ref = sim_jump(*sim_args(params))
    r = simulate_fmu(fmu_path(LOAD), stop_time=0.15, output_interval=1e-3,
                     start_values=params, output=JUMP_OUTPUTS)
    end = r[-1]
    assert not end["pushing"]
    tol_v, tol_t, tol_e = SWITCH_TOL[switch]
    close("takeoff velocity vs hopper_sim", end["takeoff_velocity"], ref["takeoff_velocity"], tol_v)
    close("takeoff time vs hopper_sim", end["takeoff_time"], ref["separation_time"], tol_t)
    close("supply energy vs hopper_sim", end["energy.supply"], ref["supply_energy"], tol_e)
    # The switch acts: not the jump with compressibility alone.
    alone = sim_jump(*sim_args(COMPRESSIBLE))["takeoff_velocity"]
    plausible("takeoff velocity moved from compressibility alone's (m/s)",
              abs(end["takeoff_velocity"] - alone), 1e-4, float("inf"))


def readme_coupling():
    """docs/fmu.md's coupling example, `push_a_mass`, as it is typed there (its `print` line,
    which runs from the repository's root, left out); the FMUs it unzips are removed."""
    text = (REPO / "docs" / "fmu.md").read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "def push_a_mass(" in b]
    assert len(blocks) == 1, "docs/fmu.md: one python block defines push_a_mass"
    code = "\n".join(line for line in blocks[0].splitlines() if not line.startswith("print("))
    ns = {}
    exec(compile(code, "docs/fmu.md:push_a_mass", "exec"), ns)
    unzip = ns["extract"]

    def extract_and_remember(path):
        d = unzip(path)
        UNZIPPED.append(d)
        return d

    ns["extract"] = extract_and_remember
    return ns["push_a_mass"]


UNZIPPED = []


@pytest.fixture(scope="module")
def push_a_mass():
    f = readme_coupling()
    yield lambda h, params=None: f(h, params=params or {}, fmu_path=fmu_path(FORCE))
    for d in UNZIPPED:
        shutil.rmtree(d, ignore_errors=True)


STEPS = (1e-3, 3e-4, 1e-4)


def first_order(errors, quantity="takeoff velocity"):
    """The errors fall in proportion to the step: each ratio within 0.6..1.6 of the
    steps' ratio (second order would be ~10 and no convergence ~1 for 3.3x and 3x): wide on
    purpose, it tells the order apart."""
    for a, b in zip(STEPS, STEPS[1:]):
        plausible(f"first order, {quantity}: error ratio {a:g}/{b:g} s over the step ratio",
                  errors[a] / errors[b] / (a / b), 0.6, 1.6)


def test_force_element_coupled_to_a_mass_as_the_readme_does_converges_to_the_jump(push_a_mass):
    # docs/fmu.md's example: the 200 kg mass with B = 1000 N s/m in Python, explicit
    # coupling (the force at the step's start drives the mass over the step, x and v held
    # in the FMU), against `hopper_sim jump`. Measured: takeoff energy 1.44 %, 0.43 %,
    # 0.17 % off at 1, 0.3, 0.1 ms (velocity 0.72 %, 0.22 %, 0.087 %), over, as the force
    # lags the velocity by the step.
    ref = sim_jump()
    got = {h: push_a_mass(h) for h in STEPS}
    energy = {h: (got[h][1] - ref["kinetic_energy"]) / ref["kinetic_energy"] for h in STEPS}
    velocity = {h: (got[h][0] - ref["takeoff_velocity"]) / ref["takeoff_velocity"] for h in STEPS}
    print("coupling errors: energy", energy, "velocity", velocity)
    assert all(e > 0 for e in energy.values())
    within("coupling error at 0.1 ms: takeoff energy", energy[1e-4], 0.003)
    within("coupling error at 0.1 ms: takeoff velocity", velocity[1e-4], 0.0015)
    first_order(energy, "takeoff energy")
    first_order(velocity)


def couple(step, params=None):
    """Variant 2 coupled to the 200 kg mass as docs/fmu.md does it: the takeoff velocity."""
    f = readme_coupling()
    try:
        return f(step, params=params or {}, fmu_path=fmu_path(FORCE))[0]
    finally:
        while UNZIPPED:
            shutil.rmtree(UNZIPPED.pop(), ignore_errors=True)


@pytest.mark.parametrize("params", [COMPRESSIBLE, ALL_SWITCHES, SEAL_AND_HEAT],
                         ids=["compressibility", "all_switches", "seal_and_heat"])
def test_compressible_force_element_coupled_to_a_mass_converges_to_its_jump(params):
    # Variant 2 on the compressible model (chamber pressures as states, RODAS3), x and v
    # held over each step, against `hopper_sim jump` with the same settings. Measured
    # with all switches: 1.06 %, 0.37 %, 0.13 % off at 1, 0.3, 0.1 ms.
    ref = sim_jump(*sim_args(params))["takeoff_velocity"]
    got = {h: couple(h, params) for h in STEPS}
    errors = {h: abs(got[h] - ref) / ref for h in STEPS}
    print("coupling errors:", params, errors)
    within("coupling error at 0.1 ms: takeoff velocity", errors[1e-4], 0.005)
    first_order(errors)
    # The effects act in the FMU, not only in the reference: the coupled run moves from
    # the paper model's coupled run as hopper_sim's jump moves from the paper jump.
    paper = sim_jump()["takeoff_velocity"]
    shift, want = got[1e-4] - couple(1e-4), ref - paper
    close_over("coupled run's shift from the paper model's vs hopper_sim's", shift, want, abs(want), 0.3)


def rolls_back_and_replays(f, run):
    """From `f`'s state now: `run(instance)` gives the same outputs after a rollback with
    getFMUState/setFMUState, and in a new instance from the serialized state. Returns
    the outputs."""
    state = f.fmu.getFMUState()
    first = run(f)
    f.fmu.setFMUState(state)
    assert run(f) == first
    # The serialized bytes are plain data: a copy of them replays in a new instance.
    blob = bytes(f.fmu.serializeFMUState(state))
    g = Opened(Path(f.path), name="replay")
    try:
        s2 = g.fmu.deserializeFMUState(blob)
        g.fmu.setFMUState(s2)
        assert run(g) == first
        g.fmu.freeFMUState(s2)
    finally:
        g.close()
    f.fmu.freeFMUState(state)
    return first


def test_rollback_with_get_and_set_fmu_state_reruns_identically():
    f = Opened(LOAD).start()
    try:
        names = ["position", "velocity", "p_a", "p_gas", "energy.supply"]
        t, h = 0.0, 1e-3
        for _ in range(20):
            f.fmu.doStep(t, h)
            t += h

        def run(inst):
            # 30 steps on, the valve throttled to 0.5 after 10 of them.
            out = []
            for k in range(30):
                inst.set("u", 1.0 if k < 10 else 0.5)
                inst.fmu.doStep(t + k * h, h)
                out.append(inst.get(*names))
            return out

        rolls_back_and_replays(f, run)
    finally:
        f.close()


def test_compressible_force_element_rolls_back_and_replays_identically():
    # Variant 2 on the compressible model with every switch on: its pressure, spool and
    # throttled gas states come back with getFMUState/setFMUState and through the
    # serialized bytes (which carry the structural parameters).
    f = Opened(FORCE).start(**ALL_SWITCHES)
    names = ["force", "p_a", "p_b", "p_gas", "gas_volume", "q_valve", "energy.supply",
             "energy.oil_compression"]
    h = 2e-4

    def run(inst, t0=50 * h, n=40):
        # A piston accelerating at 20 m/s^2 from 0.3 m/s, the valve cut to 0.3 half way.
        out = []
        for k in range(n):
            s = k * h
            inst.fmu.setFloat64([inst.vr["u"], inst.vr["x"], inst.vr["v"]],
                                [1.0 if k < n // 2 else 0.3, 0.01 + 0.3 * s + 10 * s * s,
                                 0.3 + 20 * s])
            inst.fmu.doStep(t0 + s, h)
            out.append(inst.get(*names))
        return out

    try:
        run(f, 0.0, 50)
        first = rolls_back_and_replays(f, run)
        assert first[0][1] > 0.0 and first[0] != first[-1]
    finally:
        f.close()


def refused(f, call):
    """`call` fails with fmi3Error; the reason logged with it."""
    before = len(f.log)
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == fmi3Error
    new = f.log[before:]
    assert new and new[-1][0] == fmi3Error and new[-1][1] == "logStatusError", new
    return new[-1][2]


def test_bad_input_is_refused_with_a_logged_reason():
    f = Opened(LOAD)
    try:
        vr = f.vr["accumulator.precharge_pressure"]
        msg = refused(f, lambda: f.fmu.setFloat64([vr], [5e8]))
        assert "accumulator.precharge_pressure" in msg and "out of range" in msg, msg
        assert f.fmu.getFloat64([vr]) == [92.3e5]  # unchanged
        # In range, but not below the supply: refused when initialization ends.
        f.fmu.setFloat64([vr], [250e5])
        f.fmu.enterInitializationMode(startTime=0.0)
        msg = refused(f, f.fmu.exitInitializationMode)
        assert "must be below supply_pressure" in msg, msg
        f.fmu.reset()
        assert f.fmu.getFloat64([vr]) == [92.3e5]  # reset: start values again
        # A call in the wrong state, an input out of range, a wrong time.
        msg = refused(f, lambda: f.fmu.doStep(0.0, 1e-3))
        assert "not allowed in state Instantiated" in msg, msg
        f.start()
        msg = refused(f, lambda: f.fmu.setFloat64([vr], [90e5]))
        assert "not allowed in state Step" in msg, msg
        msg = refused(f, lambda: f.set("u", 1.5))
        assert "out of range [-1, 1]" in msg, msg
        msg = refused(f, lambda: f.fmu.doStep(0.5, 1e-3))
        assert "is not the FMU's time" in msg, msg
        f.fmu.doStep(0.0, 1e-3)  # still usable
        assert f.get("velocity")[0] > 0.0
    finally:
        f.close()


def test_force_element_refuses_a_fidelity_effect_without_compressibility():
    f = Opened(FORCE)
    try:
        f.set("fidelity.spool.enabled", True)
        f.fmu.enterInitializationMode(startTime=0.0)
        msg = refused(f, f.fmu.exitInitializationMode)
        assert "fidelity.spool.enabled needs fidelity.compressibility.enabled" in msg, msg
        f.fmu.reset()
        f.start(**COMPRESSIBLE)
        # A structural parameter is fixed once initialization has ended.
        vr = f.vr["fidelity.compressibility.enabled"]
        msg = refused(f, lambda: f.fmu.setBoolean([vr], [False]))
        assert "not allowed in state Step" in msg, msg
        assert f.fmu.getBoolean([vr]) == [True]
        # The compressible model starts at tank pressure: no force before the valve has
        # fed chamber A (the paper model has the stall force at once).
        assert f.get("force", "p_a") == [0.0, 0.0]
        f.fmu.doStep(0.0, 1e-3)
        assert f.get("p_a")[0] > 1e6
    finally:
        f.close()


def test_reset_runs_the_jump_again():
    f = Opened(LOAD).start()
    try:
        t = 0.0
        for _ in range(100):
            f.fmu.doStep(t, 1e-3)
            t += 1e-3
        first = f.get("takeoff_velocity", "energy.supply")
        f.fmu.reset()
        f.start()
        t = 0.0
        for _ in range(100):
            f.fmu.doStep(t, 1e-3)
            t += 1e-3
        assert f.get("takeoff_velocity", "energy.supply") == first
        assert first[0] > 1.0
    finally:
        f.close()


def test_force_element_state_round_trips_through_bytes():
    # The serialized bytes are plain data: a copy of them deserializes to the same run.
    f = Opened(FORCE).start()
    try:
        f.fmu.setFloat64([f.vr["v"]], [0.5])
        f.fmu.doStep(0.0, 1e-3)
        s = f.fmu.getFMUState()
        blob = bytes(f.fmu.serializeFMUState(s))
        s2 = f.fmu.deserializeFMUState(bytes(bytearray(blob)))
        f.fmu.doStep(1e-3, 1e-3)
        a = f.get("force", "gas_volume")
        f.fmu.setFMUState(s2)
        f.fmu.setFloat64([f.vr["v"]], [0.5])
        f.fmu.doStep(1e-3, 1e-3)
        assert f.get("force", "gas_volume") == a
        f.fmu.freeFMUState(s)
        f.fmu.freeFMUState(s2)
    finally:
        f.close()


def warnings_in(f):
    return [m for m in f.log if m[0] == fmi3Warning]


def test_force_elements_x_ranges_over_the_stroke_it_runs_with():
    # FMI 3.0 fixes min/max when the FMU is built, and x's range is [0, cylinder.stroke], a
    # parameter: the XML leaves x unbounded and the FMU checks it against the stroke set.
    md = read_model_description(fmu_path(FORCE))
    x = {v.name: v for v in md.modelVariables}["x"]
    assert (x.min, x.max) == (None, None)
    f = Opened(FORCE).start(**{"cylinder.stroke": 0.2})
    try:
        f.fmu.setFloat64([f.vr["x"], f.vr["v"]], [0.15, 0.3])
        f.fmu.doStep(0.0, 1e-3)
        assert f.get("x") == [0.15] and f.get("force")[0] > 1e3
        msg = refused(f, lambda: f.set("x", 0.25))
        assert "x = 0.25 m" in msg and "[0, 0.2] m" in msg, msg
        assert f.get("x") == [0.15]  # unchanged
        f.fmu.doStep(1e-3, 1e-3)  # and the run goes on
        assert not warnings_in(f)
    finally:
        f.close()


def test_force_element_takes_a_stroke_below_the_legs_landing_extension(push_a_mass):
    # leg.landing_extension (0.08 m) bounds the stroke of the hopping leg, which this FMU
    # does not have (no leg.* parameter): a 50 mm stroke is accepted. The mass meets the
    # end stop at 50 mm before the separation (52.7 mm), as in `hopper_sim jump` (which
    # has the leg, so needs a landing extension within the stroke).
    md = read_model_description(fmu_path(FORCE))
    assert not [v.name for v in md.modelVariables if v.name.startswith("leg.")]
    ref = sim_jump("-p", "cylinder.stroke:=0.05", "-p", "leg.landing_extension:=0.04")
    assert ref["end_reason"] == "stroke_end"
    got = {h: push_a_mass(h, {"cylinder.stroke": 0.05})[0] for h in STEPS}
    errors = {h: abs(got[h] - ref["takeoff_velocity"]) / ref["takeoff_velocity"] for h in STEPS}
    # Measured 0.79 %, 0.18 %, 0.059 % at 1, 0.3, 0.1 ms.
    print("stroke-end coupling errors:", errors)
    within("coupling error at 0.1 ms: takeoff velocity", errors[1e-4], 0.002)
    first_order(errors)


@pytest.mark.parametrize("x, stop", [(0.1 + 1e-9, 0.1), (-1e-12, 0.0), (0.1 + 1e-3, 0.1)],
                         ids=["1e-9_past_the_stroke", "1e-12_below_0", "1mm_past_the_stroke"])
def test_positions_just_outside_the_stroke_meet_the_end_stop(x, stop):
    # Within min(1 mm, 10 % of the stroke) outside [0, stroke] the piston is at its end
    # stop: the hydraulics run there (on the compressible model, whose chamber volumes
    # follow x), the FMU says so once through the logger, and the run goes on.
    names = ["force", "p_a", "p_b", "gas_volume", "energy.oil_compression"]

    def run(xs):
        f = Opened(FORCE).start(**COMPRESSIBLE)
        try:
            out = []
            for k, xk in enumerate(xs):
                f.fmu.setFloat64([f.vr["u"], f.vr["x"], f.vr["v"]], [1.0, xk, 0.2])
                f.fmu.doStep(k * 1e-3, 1e-3)
                out.append(f.get(*names))
            return out, warnings_in(f), f.get("x")[0]
        finally:
            f.close()

    clamped, said, last = run([x, x, stop, x])
    exact, none, _ = run([stop] * 4)
    assert clamped == exact and not none
    assert last == x  # the input reads back as set
    assert len(said) == 1, said
    status, category, msg = said[0]
    assert category == "logStatusWarning" and f"x = {x!r} m" in msg and "0.001 m" in msg, msg


def test_positions_beyond_the_end_stops_tolerance_are_refused():
    f = Opened(FORCE).start()
    try:
        f.set("x", 0.05)
        for bad in (0.1 + 2e-3, -1.5e-3):
            msg = refused(f, lambda: f.set("x", bad))
            assert f"x = {bad!r} m" in msg and "tolerance of 0.001 m" in msg, msg
        assert f.get("x") == [0.05]
        f.fmu.doStep(0.0, 1e-3)  # the run goes on
        assert f.get("force")[0] > 1e3
    finally:
        f.close()


@pytest.mark.parametrize("page", ["README.md", "docs/fmu.md"])
def test_the_docs_fmpy_block_runs_as_typed(page):
    """The `simulate_fmu` example of the README's tour and of docs/fmu.md, run as typed from
    the repository's root (its FMU path is target/fmu/): it prints hopper_sim's takeoff
    velocity, 1.15177381... m/s."""
    fmu_path(LOAD)
    if FMU_DIR.resolve() != (REPO / "target" / "fmu").resolve():
        pytest.fail(f"the example reads target/fmu/, not HOPPER_FMU_DIR={FMU_DIR}")
    text = (REPO / page).read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "simulate_fmu(" in b]
    assert len(blocks) == 1, f"{page}: one python block calls simulate_fmu"
    r = subprocess.run([sys.executable, "-c", blocks[0]], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("1.15177381"), r.stdout
