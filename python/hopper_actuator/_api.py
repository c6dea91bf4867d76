"""The package's API, from the native module (``hopper_actuator/__init__.py`` imports it)."""

from ._native import (
    END_REASONS,
    PHASES,
    SWEEP_PRECHARGES,
    SWEEP_VOLUMES,
    HopsResult,
    JumpResult,
    Params,
    Simulation,
    Snapshot,
    hops,
    jump,
    optimize_precharge,
    sweep,
)


def _params_doc():
    """Params' docstring with the whole parameter table (names, units, ranges, defaults)."""
    return (Params.__doc__ or "") + "\n\nParameters (name [unit] = default, range):\n\n" + Params.table()


try:
    Params.__doc__ = _params_doc()
except (AttributeError, TypeError):  # an immutable type: Params.table() still has it
    pass

__all__ = [
    "END_REASONS",
    "PHASES",
    "SWEEP_PRECHARGES",
    "SWEEP_VOLUMES",
    "HopsResult",
    "JumpResult",
    "Params",
    "Simulation",
    "Snapshot",
    "hops",
    "jump",
    "optimize_precharge",
    "sweep",
]
