"""hopper_actuator's ROS 2 interfaces: hopper_actuator.msg, .srv and .action.

CMakeLists.txt installs this as the generated package's __init__.py. The Python package
of python/ (``pip install ./python``: Params, jump, Simulation, the Gymnasium
environment) has the same name; whichever of the two is found first on sys.path, both
import, and ``import hopper_actuator`` gives the package's API when it is installed.
"""

from importlib.util import find_spec
from pkgutil import extend_path

__path__ = extend_path(__path__, __name__)

if find_spec(__name__ + "._api") is not None:
    from ._api import *  # noqa: F401,F403
    from ._api import __all__  # noqa: F401
