"""Draws docs/figures/fmu_vs_hopper_sim.png: FMPy's run of HopperActuator.fmu at 1 ms
communication steps beside hopper_sim's 40 mL jump. Needs the FMU (bash
launch_scripts/build_fmu.sh) and the venv (source launch_scripts/ros_env.sh):

    python launch_scripts/plot_fmu.py
"""

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from fmpy import simulate_fmu

REPO = Path(__file__).resolve().parent.parent
FMU = REPO / "target" / "fmu" / "HopperActuator.fmu"
OUT = REPO / "docs" / "figures" / "fmu_vs_hopper_sim.png"

names = ["velocity", "p_a", "p_gas"]
r = simulate_fmu(str(FMU), stop_time=0.1, output_interval=1e-3, output=names)
with tempfile.TemporaryDirectory() as d:
    csv = Path(d) / "fmpy.csv"
    with open(csv, "w") as f:
        f.write("time," + ",".join(names) + "\n")
        for row in r:
            f.write(",".join(repr(float(row[n])) for n in ["time", *names]) + "\n")
    subprocess.run(
        ["cargo", "run", "--quiet", "--locked", "--release", "-p", "hopper_actuator_fmu",
         "--example", "fmu_vs_sim", "--", str(csv), str(OUT)],
        cwd=REPO, check=True, env=os.environ,
    )
print(f"wrote {OUT}", file=sys.stderr)
