"""The hopping leg as a Gymnasium environment: ``HopperActuator-v0``.

The vertical leg of hopper_actuator (the paper model, or the compressible one when the
params switch any fidelity effect on) under an external valve command, stepped one
control period per action: the live run the ROS 2 node's external control drives.

- Observation (float64, SI): piston position (m), piston velocity (m/s), chamber
  pressures p_a, p_b and the accumulator's gas pressure (Pa), body height (m) and
  vertical velocity (m/s), phase (0 stance, 1 flight, 2 landing).
- Action: the valve opening in [-1, 1] (shape (1,)), held for ``control_period`` s
  (default 1 ms).
- Reward, at the step a hop's flight ends (0 at every other step):
  ``-height_weight * |apex - target| / target - energy_weight * E / (m g target)``, with
  apex the highest body height of the flight above its takeoff (sampled every period),
  E the supply energy since the last hop ended (J) and m the load (kg). Or
  ``reward_fn(info)`` of that step's info (keys hop, apex_height_m, supply_energy_J,
  takeoff_velocity_m_per_s, target_height_m).
- Episode end: ``terminated`` after ``max_hops`` hops, on a fall (the leg lands onto its
  bottom stop, or the piston goes below it; info ``fall``) or a refusal (an opening outside [-1, 1] or a failed period;
  info ``refused`` with the reason); ``truncated`` at ``max_time`` s.
- ``reset(seed=...)``: with ``randomize=True`` the precharge (Pa), the load (kg) and the
  target apex height (m) are drawn uniformly from ``precharge_range``, ``mass_range`` and
  ``target_range`` (defaults below) with the environment's seeded generator.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ._native import EnvCore, Params

#: Default ranges that ``reset`` draws from with ``randomize=True``.
PRECHARGE_RANGE = (7.0e6, 1.2e7)  # Pa
MASS_RANGE = (150.0, 250.0)  # kg
TARGET_RANGE = (0.01, 0.05)  # m


class HopperEnv(gym.Env):
    """The vertical hopping leg under an external valve command (see the module doc)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        params: Params | None = None,
        *,
        control_period: float = 1e-3,
        target_height: float = 0.03,
        max_hops: int = 5,
        max_time: float = 10.0,
        height_weight: float = 1.0,
        energy_weight: float = 0.01,
        reward_fn=None,
        randomize: bool = False,
        precharge_range=PRECHARGE_RANGE,
        mass_range=MASS_RANGE,
        target_range=TARGET_RANGE,
        render_mode=None,
    ):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: this environment does not render")
        if not (math.isfinite(control_period) and control_period > 0):
            raise ValueError(f"control_period must be a finite time > 0 s, got {control_period}")
        if not (math.isfinite(max_time) and max_time > 0):
            raise ValueError(f"max_time must be a finite time > 0 s, got {max_time}")
        self.params = params if params is not None else Params()
        self.control_period = float(control_period)
        self.target_height = float(target_height)
        self.max_hops = int(max_hops)
        self.max_time = float(max_time)
        self.height_weight = float(height_weight)
        self.energy_weight = float(energy_weight)
        self.reward_fn = reward_fn
        self.randomize = bool(randomize)
        self.precharge_range = tuple(precharge_range)
        self.mass_range = tuple(mass_range)
        self.target_range = tuple(target_range)
        self.render_mode = None
        self._max_steps = max(1, math.ceil(self.max_time / self.control_period - 1e-9))
        high = np.full(8, np.inf)
        high[7] = 2.0
        low = -high
        low[7] = 0.0
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float64)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(1,), dtype=np.float32)
        # Checks every setting now (a bad one raises here, not at the first reset).
        self._core = self._make(self.params, self.target_height)
        self._steps = 0
        self._target = self.target_height

    def _make(self, params: Params, target: float) -> EnvCore:
        return EnvCore(
            params,
            self.control_period,
            target_height=target,
            max_hops=self.max_hops,
            height_weight=self.height_weight,
            energy_weight=self.energy_weight,
        )

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        params, target = self.params, self.target_height
        if self.randomize:
            rng = self.np_random
            params = params.with_changes(
                {
                    "accumulator.precharge_pressure": float(rng.uniform(*self.precharge_range)),
                    "load.mass": float(rng.uniform(*self.mass_range)),
                }
            )
            target = float(rng.uniform(*self.target_range))
        self._core = self._make(params, target)
        self._steps = 0
        self._target = target
        info = {"target_height_m": target, "params": params}
        return self._core.observe(), info

    def step(self, action):
        obs, reward, terminated, info = self._core.step(action)
        self._steps += 1
        if "hop" in info:
            info["target_height_m"] = self._target
            if self.reward_fn is not None:
                reward = float(self.reward_fn(info))
        return obs, reward, terminated, self._steps >= self._max_steps and not terminated, info

    @property
    def core(self) -> EnvCore:
        """The episode's engine: time (s), hops, supply_energy (J), model."""
        return self._core


gym.register(
    id="HopperActuator-v0",
    entry_point="hopper_actuator.gym:HopperEnv",
)
