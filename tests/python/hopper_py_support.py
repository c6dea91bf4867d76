"""What the Python package's tests (tests/python/) share: the package built from python/
(`pip install ./python`, as tests/run_all.sh does) and hopper_sim for the bit-for-bit checks.

Not a conftest.py: the rclpy suite imports its helpers with `from conftest import ...`,
which a second conftest module would shadow. Without the package, each test module is
skipped with the command that installs it; under HOPPER_REQUIRE_ROS (CI) it fails instead,
as the rest of the suite does.
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SIM_BIN = Path(os.environ.get("HOPPER_SIM_BIN", REPO / "target" / "release" / "hopper_sim"))
REQUIRED = bool(os.environ.get("HOPPER_REQUIRE_ROS"))

try:
    import hopper_actuator

    MISSING = None if hasattr(hopper_actuator, "jump") else (
        f"'hopper_actuator' is {hopper_actuator.__path__}, the ROS 2 interfaces alone: "
        "rebuild them (bash launch_scripts/setup_ros_env.sh --force) and pip install ./python"
    )
except ImportError as e:
    MISSING = f"{e}: .venv/bin/pip install ./python"



def require_package():
    """Skips the calling test module without the package (fails under HOPPER_REQUIRE_ROS)."""
    if MISSING is None:
        return
    if REQUIRED:
        raise ImportError(f"tests/python needs the hopper_actuator package: {MISSING}")
    pytest.skip(MISSING, allow_module_level=True)


@pytest.fixture(scope="session")
def hopper_sim():
    """hopper_sim ARGS... -> its --json output, parsed; or its stdout text (json=False)."""
    if not SIM_BIN.exists():
        pytest.fail(f"{SIM_BIN} not built: cargo build --release --bins")

    def run(*args, json_out=True, cwd=None):
        out = subprocess.run(
            [str(SIM_BIN), *args], check=True, capture_output=True, text=True, cwd=cwd
        ).stdout
        return json.loads(out) if json_out else out

    return run
