"""Model parameters of the reference solution, named as hopper_sim's `-p NAME:=VALUE`.

Defaults: the paper's Table II (p_s 210 bar, p_t 0, p_n 210 bar, q_n 30 L/min, m 200 kg,
D 25 mm, d 16 mm, stroke 0.1 m, B 1000 N/(m/s)), its 40 mL / 92.3 bar accumulator with
n = 1.4 (eq. 9), and the fidelity defaults of README.md's parameter table. Everything SI.
"""

from dataclasses import dataclass, field, fields, replace

# Field name -> hopper_sim parameter name (README parameter table).
_CLI_NAMES = {
    "supply_pressure": "supply_pressure",
    "tank_pressure": "tank_pressure",
    "rated_flow": "valve.rated_flow",
    "rated_pressure_drop": "valve.rated_pressure_drop",
    "piston_diameter": "cylinder.piston_diameter",
    "rod_diameter": "cylinder.rod_diameter",
    "stroke": "cylinder.stroke",
    "mass": "load.mass",
    "viscous_friction": "load.viscous_friction",
    "accumulator": "accumulator.enabled",
    "volume": "accumulator.volume",
    "precharge": "accumulator.precharge_pressure",
    "polytropic_index": "accumulator.polytropic_index",
    "compressible": "fidelity.compressibility.enabled",
    "bulk_modulus": "fidelity.compressibility.bulk_modulus",
    "air_fraction": "fidelity.compressibility.air_fraction",
    "air_polytropic_index": "fidelity.compressibility.air_polytropic_index",
    "dead_volume_a": "fidelity.dead_volume_a",
    "dead_volume_b": "fidelity.dead_volume_b",
    "line_volume": "fidelity.line_volume",
    "spool": "fidelity.spool.enabled",
    "spool_frequency": "fidelity.spool.natural_frequency",
    "spool_damping": "fidelity.spool.damping_ratio",
    "throttle": "fidelity.accumulator_throttle.enabled",
    "throttle_rated_flow": "fidelity.accumulator_throttle.rated_flow",
    "throttle_rated_pressure_drop": "fidelity.accumulator_throttle.rated_pressure_drop",
    "leakage": "fidelity.leakage.enabled",
    "leakage_coefficient": "fidelity.leakage.coefficient",
    "thermal_time_constant": "accumulator.thermal_time_constant",
    "gas_temperature": "accumulator.gas_temperature",
    "coulomb_friction": "cylinder.coulomb_friction",
    "stribeck_friction": "cylinder.stribeck_friction",
    "stribeck_velocity": "cylinder.stribeck_velocity",
    "friction_smoothing_velocity": "cylinder.friction_smoothing_velocity",
}


@dataclass(frozen=True)
class Params:
    # paper, Table II
    supply_pressure: float = 210e5
    tank_pressure: float = 0.0
    rated_flow: float = 30e-3 / 60.0
    rated_pressure_drop: float = 210e5
    piston_diameter: float = 0.025
    rod_diameter: float = 0.016
    stroke: float = 0.1
    mass: float = 200.0
    viscous_friction: float = 1000.0
    # accumulator (eq. 9): 40 mL at 92.3 bar, adiabatic
    accumulator: bool = True
    volume: float = 40e-6
    precharge: float = 92.3e5
    polytropic_index: float = 1.4
    # beyond the paper (README "Fidelity beyond the paper"; defaults of the parameter table)
    compressible: bool = False
    bulk_modulus: float = 1.4e9
    air_fraction: float = 0.0
    air_polytropic_index: float = 1.4
    dead_volume_a: float = 2e-6
    dead_volume_b: float = 2e-6
    line_volume: float = 1e-6
    spool: bool = False
    spool_frequency: float = 150.0
    spool_damping: float = 0.7
    throttle: bool = False
    throttle_rated_flow: float = 5e-4
    throttle_rated_pressure_drop: float = 5e5
    leakage: bool = False
    leakage_coefficient: float = 1e-13
    # gas heat exchange (docs/physics.md, src/model/gas_heat.rs header): 0 = off
    thermal_time_constant: float = 0.0
    gas_temperature: float = 293.15
    # piston seal friction (docs/physics.md, src/model/seal_friction.rs header): 0 = off
    coulomb_friction: float = 0.0
    stribeck_friction: float = 0.0
    stribeck_velocity: float = 0.01
    friction_smoothing_velocity: float = 0.001

    def replace(self, **kw):
        return replace(self, **kw)

    def cli_args(self):
        """`-p NAME:=VALUE` for every field (full precision), for hopper_sim."""
        out = []
        for f in fields(self):
            value = getattr(self, f.name)
            text = ("true" if value else "false") if isinstance(value, bool) else repr(float(value))
            out += ["-p", f"{_CLI_NAMES[f.name]}:={text}"]
        return out


@dataclass
class Result:
    """One jump's outcome, as both models report it (SI units)."""

    takeoff_velocity: float
    kinetic_energy: float
    separation_time: float
    separation_position: float
    end_reason: str
    accumulator_empty_time: float | None
    supply_energy: float
    friction_energy: float
    events: list = field(default_factory=list)
    steps: int = 0
