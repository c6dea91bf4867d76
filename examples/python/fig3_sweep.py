"""The paper's Fig. 3 from one sweep call: the load's kinetic energy against the
accumulator's precharge, one curve per volume, with the no-accumulator jump as a line.

    .venv/bin/pip install matplotlib
    .venv/bin/python examples/python/fig3_sweep.py [--out fig3.png]
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hopper_actuator as ha  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--out", default="fig3.png")
args = ap.parse_args()

volumes = [10e-6, 20e-6, 40e-6, 80e-6]  # m^3
precharges = np.arange(10e5, 200e5 + 1, 0.5e5)  # Pa
grid = ha.sweep(None, volumes, precharges)  # every core, the GIL released
baseline = ha.jump(ha.Params({"accumulator.enabled": False})).kinetic_energy

fig, ax = plt.subplots(figsize=(6, 4))
for i, v in enumerate(volumes):
    ax.plot(precharges / 1e5, grid["kinetic_energy_J"][i], label=f"{v * 1e6:.0f} mL")
ax.axhline(baseline, color="k", ls="--", lw=1, label="no accumulator")
ax.set_xlabel("precharge pressure P0 (bar)")
ax.set_ylabel("kinetic energy at separation (J)")
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(args.out, dpi=120)
best = np.unravel_index(np.argmax(grid["kinetic_energy_J"]), grid["kinetic_energy_J"].shape)
print(f"{args.out}: {grid['kinetic_energy_J'].size} jumps; best {grid['kinetic_energy_J'][best]:.2f} J "
      f"at {volumes[best[0]] * 1e6:.0f} mL, {precharges[best[1]] / 1e5:.1f} bar")
