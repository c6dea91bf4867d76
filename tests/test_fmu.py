"""The actuator as an FMI 3.0 co-simulation FMU (target/fmu/, built by
launch_scripts/build_fmu.sh), checked by a client nobody here wrote: FMPy validates both
variants against the FMI 3.0 schema it ships, simulates variant 1's jump at two
communication steps against `hopper_sim jump`, couples variant 2 to a mass in a Python
loop, rolls back with getFMUState/setFMUState, replays a serialized state, and sees bad
input refused with fmi3Error and a logged reason."""

import os
import shutil
from pathlib import Path

import pytest

from conftest import REPO, require, sim_jump

fmpy = require("fmpy")

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback  # noqa: E402
from fmpy.fmi3 import fmi3Error  # noqa: E402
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
    assert by_name["accumulator.enabled"].causality == "structuralParameter"
    units = {u.name for u in md.unitDefinitions}
    assert {"Pa", "m", "m/s", "N", "m^3/s"} <= units


JUMP_OUTPUTS = ["takeoff_velocity", "takeoff_kinetic_energy", "takeoff_time", "energy.supply",
                "energy.residual", "pushing"]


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
    # The separation is located inside doStep: the communication step does not enter.
    # Measured 4.7e-12 / 8.4e-11 m/s off at 0.1 / 5 ms with the accumulator.
    assert abs(end["takeoff_velocity"] - ref["takeoff_velocity"]) < 1e-6
    assert abs(end["takeoff_kinetic_energy"] - ref["kinetic_energy"]) < 1e-6 * ref["kinetic_energy"]
    assert abs(end["takeoff_time"] - ref["separation_time"]) < 1e-6
    assert abs(end["energy.supply"] - ref["supply_energy"]) < 1e-6 * ref["supply_energy"]
    assert abs(end["energy.residual"]) < 1e-6 * ref["supply_energy"]
    # Before the separation the load is pushed and the takeoff outputs are 0.
    before = r[r["time"] < ref["separation_time"] - step]
    assert before["pushing"].all() and (before["takeoff_velocity"] == 0).all()


@pytest.mark.parametrize("step", [1e-3, 5e-3], ids=["1ms", "5ms"])
def test_compressible_model_through_the_fmu_gives_hopper_sims_jump(step):
    # A fidelity switch (a structural parameter) selects the compressible model, RODAS3 at
    # stiff_rtol 1e-7: the communication steps clip its steps, which moves the result at
    # the level of that tolerance (tests/engine.rs), so 1e-6 relative here. Measured 5.7e-9
    # and 1.0e-9 relative at 1 / 5 ms.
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
    assert abs(end["takeoff_velocity"] - ref["takeoff_velocity"]) < 1e-6 * ref["takeoff_velocity"]
    assert abs(end["takeoff_time"] - ref["separation_time"]) < 1e-6
    # Oil compressibility: not the paper model's jump.
    assert abs(end["takeoff_velocity"] - sim_jump()["takeoff_velocity"]) > 1e-4


def couple(step, t_end=0.2):
    """Variant 2 with the mechanics in Python: a 200 kg mass with viscous friction B,
    explicit coupling (the force of the step's start drives the mass over the step,
    semi-implicit Euler). Returns the takeoff velocity: the velocity where the push
    F - B*v falls to zero, interpolated linearly between two steps."""
    f = Opened(FORCE).start()
    try:
        t, x, v = 0.0, 0.0, 0.0
        prev = None
        while t < t_end:
            f.fmu.setFloat64([f.vr["u"], f.vr["x"], f.vr["v"]], [1.0, x, v])
            force = f.get("force")[0]
            push = force - B * v
            if push <= 0.0:
                v0, p0 = prev
                return v0 + (v - v0) * p0 / (p0 - push)
            prev = (v, push)
            f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            v += push / MASS * step
            x = min(x + v * step, 0.1)
            t += step
        raise AssertionError("no separation")
    finally:
        f.close()


def test_force_element_coupled_to_a_mass_converges_to_the_jump():
    ref = sim_jump()["takeoff_velocity"]
    errors = {h: abs(couple(h) - ref) / ref for h in (1e-3, 3e-4, 1e-4)}
    print("coupling errors:", errors)
    assert errors[1e-4] < 0.005
    # First order in the step (explicit coupling): the error falls as the step shrinks.
    assert errors[1e-3] > errors[3e-4] > errors[1e-4]


def test_rollback_with_get_and_set_fmu_state_reruns_identically():
    f = Opened(LOAD).start()
    try:
        names = ["position", "velocity", "p_a", "p_gas", "energy.supply"]
        t, h = 0.0, 1e-3
        for _ in range(20):
            f.fmu.doStep(t, h)
            t += h
        state = f.fmu.getFMUState()
        def run(inst):
            # 30 steps on, the valve throttled to 0.5 after 10 of them.
            out = []
            for k in range(30):
                inst.set("u", 1.0 if k < 10 else 0.5)
                inst.fmu.doStep(t + k * h, h)
                out.append(inst.get(*names))
            return out

        first = run(f)
        f.fmu.setFMUState(state)
        assert run(f) == first
        # The serialized state replays to the same outputs in a new instance.
        blob = f.fmu.serializeFMUState(state)
        g = Opened(LOAD, name="replay")
        try:
            s2 = g.fmu.deserializeFMUState(blob)
            g.fmu.setFMUState(s2)
            assert run(g) == first
            g.fmu.freeFMUState(s2)
        finally:
            g.close()
        f.fmu.freeFMUState(state)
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
