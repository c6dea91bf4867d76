"""A short random-policy episode and a PD policy in HopperActuator-v0.

The random policy draws openings in [-1, 1]; the PD holds the leg at 50 mm (the gains of
launch_scripts/valve_controller.py pd). Then an open/close policy hops.

    .venv/bin/python examples/python/policies.py
"""

import gymnasium as gym
import numpy as np

import hopper_actuator.gym  # noqa: F401 (registers HopperActuator-v0)

env = gym.make("HopperActuator-v0", target_height=0.03, max_hops=3)

# A random policy: a few hundred ms of noise on the valve.
obs, info = env.reset(seed=1)
env.action_space.seed(1)
total, steps = 0.0, 0
for steps in range(1, 301):
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    total += reward
    if terminated or truncated:
        break
print(f"random: {steps} steps, x = {obs[0] * 1e3:.2f} mm, reward {total:.3f}, ended: {terminated or truncated} {info}")

# A PD on the piston position: u = 20*(0.05 - x) - 0.5*v.
obs, info = env.reset(seed=0)
for k in range(1000):
    u = np.clip(20.0 * (0.05 - obs[0]) - 0.5 * obs[1], -1.0, 1.0)
    obs, reward, terminated, truncated, info = env.step(np.array([u], dtype=np.float32))
print(f"PD: after 1 s x = {obs[0] * 1e3:.3f} mm (target 50 mm), p_a = {obs[2] / 1e5:.1f} bar")

# Open in stance while extending, retract in flight, closed in the landing: max-effort hops.
obs, info = env.reset(seed=0)
while True:
    phase, x, v = obs[7], obs[0], obs[1]
    u = 1.0 if phase == 0 and v >= 0 else (-1.0 if phase == 1 and x > 0.08 else 0.0)
    obs, reward, terminated, truncated, info = env.step(np.array([u], dtype=np.float32))
    if "hop" in info:
        print(f"hop {info['hop']}: apex {info['apex_height_m'] * 1e3:.1f} mm, "
              f"supply {info['supply_energy_J']:.0f} J, reward {reward:.3f}")
    if terminated or truncated:
        break
