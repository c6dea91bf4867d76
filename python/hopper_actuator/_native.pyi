"""Type stubs of hopper_actuator's native module (SI units throughout)."""

from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

ParamValue = Union[bool, int, float, str]
Trace = Dict[str, np.ndarray]

PHASES: List[str]
END_REASONS: List[str]
SWEEP_VOLUMES: List[float]
SWEEP_PRECHARGES: List[float]

class ParamSpec(TypedDict, total=False):
    name: str
    kind: str
    unit: str
    min: float
    max: float
    default: ParamValue
    description: str

class Params:
    """The settings by the parameter table's dotted names (SI); immutable, pickles."""

    def __init__(self, changes: Optional[Mapping[str, ParamValue]] = None, **kwargs: ParamValue) -> None: ...
    @staticmethod
    def from_yaml(path: str, node: str = "/hopper_actuator") -> "Params": ...
    @staticmethod
    def every_effect() -> "Params": ...
    def with_changes(self, changes: Optional[Mapping[str, ParamValue]] = None, **kwargs: ParamValue) -> "Params": ...
    def __getitem__(self, name: str) -> ParamValue: ...
    def __contains__(self, name: str) -> bool: ...
    def to_dict(self) -> Dict[str, ParamValue]: ...
    def changes(self) -> Dict[str, ParamValue]: ...
    @staticmethod
    def names() -> List[str]: ...
    @staticmethod
    def spec(name: str) -> ParamSpec: ...
    @staticmethod
    def describe(name: str) -> str: ...
    @staticmethod
    def table() -> str: ...
    def __eq__(self, other: object) -> bool: ...

class Event(TypedDict):
    time: float
    kind: str
    position: float
    velocity: float

class EnergyAudit(TypedDict):
    supply: float
    tank: float
    throttling: float
    friction: float
    gas_stored: float
    kinetic: float
    inlet_throttling: float
    leakage: float
    oil_compression: float
    seal_friction: float
    gas_heat: float
    residual: float

class _Result:
    """What both result types have (not a class at run time)."""

    @property
    def trace(self) -> Trace: ...
    @property
    def events(self) -> List[Event]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def keys(self) -> List[str]: ...
    def __getattr__(self, name: str) -> Any: ...

class JumpResult(_Result):
    """One jump: the fields of `hopper_sim jump --json` as attributes."""

    end_reason: str
    takeoff_velocity: float
    kinetic_energy: float
    supply_energy: float
    separation_time: float
    separation_position: float
    peak_power: float
    peak_chamber_a_pressure: float
    peak_chamber_b_pressure: float
    peak_gas_pressure: float
    accumulator_enabled: bool
    precharge_pressure: float
    accumulator_volume: float
    energy_residual: float
    work_amplification: float
    energy: EnergyAudit
    peak_oil_volume: float
    accumulator_empty_time: Optional[float]
    baseline_kinetic_energy: Optional[float]
    steps: int
    # The commanded jump's (mode="target_velocity" or auto_precharge) extra fields.
    hop: int
    apex_height: float
    peak_landing_force: float
    landing_energy_recovered: float
    mode: int
    target: float

class HopsResult(_Result):
    """A hop sequence: the fields of `hopper_sim hop --json` as attributes."""

    target: Dict[str, Any]
    precharge_pressure: float
    fidelity: str
    hops: List[Dict[str, Any]]
    energy: EnergyAudit
    potential_energy: float
    impact_loss: float
    end_time: float

class Optimum(TypedDict):
    volume: float
    optimal_precharge: float
    kinetic_energy: float
    takeoff_velocity: float
    baseline_kinetic_energy: float
    work_amplification: float
    evaluations: int

def jump(
    params: Optional[Params] = None,
    *,
    mode: str = "max_effort",
    target: Optional[float] = None,
    auto_precharge: bool = False,
    rate_hz: Optional[float] = None,
    opening: float = 1.0,
    rtol: float = 1e-10,
    stiff_rtol: float = 1e-7,
) -> JumpResult: ...
def hops(
    params: Optional[Params] = None,
    n: int = 5,
    *,
    target_height: Optional[float] = None,
    target_velocity: Optional[float] = None,
    auto_precharge: bool = False,
    rate_hz: Optional[float] = None,
    opening: float = 1.0,
    rtol: float = 1e-10,
    stiff_rtol: float = 1e-7,
) -> HopsResult: ...
def optimize_precharge(
    params: Optional[Params] = None,
    volume: Optional[float] = None,
    *,
    min_precharge: float = 1e5,
    max_precharge: Optional[float] = None,
    opening: float = 1.0,
    rtol: float = 1e-10,
    stiff_rtol: float = 1e-7,
) -> Optimum: ...
def sweep(
    params: Optional[Params] = None,
    volumes: Optional[Union[Sequence[float], npt.NDArray[np.float64]]] = None,
    precharges: Optional[Union[Sequence[float], npt.NDArray[np.float64]]] = None,
    *,
    threads: Optional[int] = None,
    opening: float = 1.0,
    rtol: float = 1e-10,
    stiff_rtol: float = 1e-7,
) -> Dict[str, np.ndarray]: ...
def _time_rust_jump(params: Optional[Params] = None, n: int = 1000) -> float: ...

class Interval(TypedDict):
    samples: Trace
    events: List[Dict[str, Any]]
    located: List[Dict[str, Any]]
    status: str

class Snapshot:
    @property
    def time(self) -> float: ...

class Simulation:
    """The steppable engine of a leg scenario ("jump" or "hops")."""

    def __init__(
        self,
        params: Optional[Params] = None,
        scenario: str = "jump",
        *,
        hops: int = 1,
        rate_hz: Optional[float] = 1000.0,
        opening: float = 1.0,
        rtol: float = 1e-10,
        stiff_rtol: float = 1e-7,
    ) -> None: ...
    def advance_to(self, t: float, opening: Optional[float] = None) -> Interval: ...
    @property
    def time(self) -> float: ...
    @property
    def state(self) -> Dict[str, Union[float, bool, str]]: ...
    @property
    def steps(self) -> int: ...
    @property
    def done(self) -> bool: ...
    @property
    def end_reason(self) -> Optional[str]: ...
    @property
    def events(self) -> List[Dict[str, Any]]: ...
    @property
    def model(self) -> str: ...
    @property
    def params(self) -> Params: ...
    @property
    def scenario(self) -> str: ...
    def snapshot(self) -> Snapshot: ...
    def restore(self, snapshot: Snapshot) -> None: ...
    def copy(self) -> "Simulation": ...

class EnvCore:
    observation_names: List[str]
    def __init__(
        self,
        params: Params,
        control_period: float = 1e-3,
        *,
        target_height: float = 0.03,
        max_hops: int = 5,
        height_weight: float = 1.0,
        energy_weight: float = 0.01,
    ) -> None: ...
    def observe(self) -> npt.NDArray[np.float64]: ...
    def step(self, action: Union[float, npt.NDArray[Any]]) -> Tuple[npt.NDArray[np.float64], float, bool, Dict[str, Any]]: ...
    @property
    def time(self) -> float: ...
    @property
    def hops(self) -> int: ...
    @property
    def supply_energy(self) -> float: ...
    @property
    def model(self) -> str: ...
