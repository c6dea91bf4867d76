"""The optimal precharge and the work amplification against the accumulator's volume.

    .venv/bin/python examples/python/optimum_vs_volume.py [--out optimum.png]
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hopper_actuator as ha  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--out", default="optimum.png")
args = ap.parse_args()

volumes = np.geomspace(5e-6, 160e-6, 12)  # m^3
best = [ha.optimize_precharge(None, float(v)) for v in volumes]
for o in best:
    print(f"{o['volume'] * 1e6:6.1f} mL: {o['optimal_precharge'] / 1e5:6.2f} bar, "
          f"{o['kinetic_energy']:6.2f} J, amplification {o['work_amplification']:.3f}")

fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
a.semilogx(volumes * 1e6, [o["optimal_precharge"] / 1e5 for o in best], "o-")
a.set_ylabel("optimal precharge (bar)")
b.semilogx(volumes * 1e6, [o["work_amplification"] for o in best], "o-")
b.set_ylabel("work amplification")
b.set_xlabel("accumulator volume V0 (mL)")
for ax in (a, b):
    ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(args.out, dpi=120)
print(args.out)
