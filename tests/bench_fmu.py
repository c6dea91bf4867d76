"""Times HopperActuator.fmu through FMPy: the 40 mL jump (74 steps of 1 ms, to the separation at 73.3 ms). Prints
the whole simulate_fmu run's wall time and the FMU's own time per doStep, which the FMU
measures inside the library and logs at fmi3Terminate (debug logging on). Not a test
(pytest does not collect bench_*); run it on an idle machine:

    python tests/bench_fmu.py [runs]
"""

import re
import sys
import time
from pathlib import Path

from fmpy import simulate_fmu

FMU = Path(__file__).resolve().parent.parent / "target" / "fmu" / "HopperActuator.fmu"


def main(runs=20):
    walls, per_step = [], []
    for _ in range(runs):
        lines = []

        def logger(env, status, category, message):
            lines.append(message.decode())

        t0 = time.perf_counter()
        simulate_fmu(str(FMU), stop_time=0.074, output_interval=1e-3, debug_logging=True,
                     logger=logger, output=["velocity"])
        walls.append(time.perf_counter() - t0)
        m = [re.search(r"doStep: (\d+) calls, ([\d.]+) us", l) for l in lines]
        m = [x for x in m if x]
        assert m, lines
        per_step.append(float(m[-1].group(2)))
    walls.sort()
    per_step.sort()
    print(f"simulate_fmu, 74 steps of 1 ms (the push): median {1e3 * walls[len(walls) // 2]:.2f} ms per run")
    print(f"doStep inside the FMU: median {per_step[len(per_step) // 2]:.2f} us per call")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
