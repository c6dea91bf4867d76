"""hopper_actuator: a hydraulic servo actuator with a miniature gas accumulator, after
"Work Amplification of the Hydraulic Servo Actuator with a Miniature Accumulator".

The same Rust physics core as ``hopper_sim`` and the ROS 2 node, in SI units:

- ``Params``: the settings, by the parameter table's dotted names (``Params.table()``).
- ``jump``, ``hops``, ``optimize_precharge``, ``sweep``: the runs of ``hopper_sim jump``,
  ``hop``, ``optimize`` and ``sweep``, with their ``--json`` fields and numpy traces.
- ``Simulation``: the steppable engine (``advance_to``, ``snapshot``/``restore``).
- ``hopper_actuator.gym``: the Gymnasium environment ``HopperActuator-v0``.
- ``hopper_actuator.dask``: the sweep split over a Dask cluster.
"""

# The ROS 2 interfaces of this package (hopper_actuator.msg, .srv, .action from a colcon
# build) are a package of the same name: extending the path lets both be imported.
from pkgutil import extend_path

__path__ = extend_path(__path__, __name__)

from ._api import *  # noqa: E402,F401,F403
from ._api import __all__  # noqa: E402,F401
