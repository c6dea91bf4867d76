"""The Gymnasium environment: Gymnasium's own checker passes, a seeded episode is
reproducible, and the leg hops under a PD policy on both models."""

from hopper_py_support import require_package

require_package()

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hopper_actuator as ha
from accuracy import plausible, rel_err, within
from hopper_actuator.gym import HopperEnv

# Every fidelity effect, as the docs' fidelity table's last row.
ALL_EFFECTS = {
    "fidelity.compressibility.enabled": True,
    "fidelity.compressibility.air_fraction": 0.005,
    "fidelity.spool.enabled": True,
    "fidelity.accumulator_throttle.enabled": True,
    "fidelity.leakage.enabled": True,
}


def test_every_effect_is_the_docs_row():
    assert ha.Params.every_effect() == ha.Params(ALL_EFFECTS)


# The observation's quantities are unbounded (SI values, documented): the checker warns.
@pytest.mark.filterwarnings("ignore:.*Box observation space")
def test_check_env_passes():
    env = gym.make("HopperActuator-v0")
    check_env(env.unwrapped, skip_render_check=True)
    check_env(HopperEnv(randomize=True), skip_render_check=True)
    assert env.observation_space.shape == (8,) and env.action_space.shape == (1,)


def episode(env, seed, policy, steps=3000):
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    rewards, infos = [], []
    for _ in range(steps):
        obs, r, terminated, truncated, info = env.step(policy(obs))
        out.append(obs)
        rewards.append(r)
        if info:
            infos.append(info)
        if terminated or truncated:
            break
    return np.array(out), np.array(rewards), infos


@pytest.mark.filterwarnings("ignore:.*Box observation space")
def test_a_seeded_episode_is_reproducible():
    env = HopperEnv(randomize=True, max_hops=2)
    random = lambda obs: env.action_space.sample()  # noqa: E731
    a = episode(env, 7, random)
    b = episode(env, 7, random)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    c = episode(env, 8, random)
    assert not np.array_equal(a[0][:50], c[0][:50])
    # The draws stay in the documented ranges.
    _, info = env.reset(seed=3)
    assert 0.01 <= info["target_height_m"] <= 0.05
    assert 7e6 <= info["params"]["accumulator.precharge_pressure"] <= 1.2e7


def pd(obs, target=0.05):
    """launch_scripts/valve_controller.py pd with its default gains."""
    return np.array([np.clip(20.0 * (target - obs[0]) - 0.5 * obs[1], -1, 1)], dtype=np.float32)


def bang(obs):
    """Open in stance while extending, retract in flight, closed otherwise (max-effort hops)."""
    phase, x, v = obs[7], obs[0], obs[1]
    u = 1.0 if phase == 0 and v >= 0 else (-1.0 if phase == 1 and x > 0.08 else 0.0)
    return np.array([u], dtype=np.float32)


@pytest.mark.parametrize("changes", [{}, ALL_EFFECTS], ids=["paper", "all_effects"])
def test_policies(changes):
    env = HopperEnv(ha.Params(changes), max_hops=3)
    obs, rewards, infos = episode(env, 0, pd, steps=1000)
    # The PD holds the leg at 50 mm (src/scenario/live_run.rs: within 1 mm over the
    # second half of 1 s, on both models).
    plausible("the PD's worst |x - 50 mm| over the second half (m)",
              np.max(np.abs(obs[500:, 0] - 0.05)), 0.0, 1e-3)
    obs, rewards, infos = episode(env, 0, bang)
    hops = [i for i in infos if "hop" in i]
    assert len(hops) == 3, infos
    # Each hop's reward is the documented formula of its info.
    m, g, h = 200.0, 9.80665, 0.03
    for i, r in zip(hops, rewards[np.nonzero(rewards)]):
        formula = -abs(i["apex_height_m"] - h) / h - 0.01 * i["supply_energy_J"] / (m * g * h)
        # The same formula in Rust: equal to the last bits (measured 0).
        within("the hop's reward against its documented formula", rel_err(r, formula), 2e-14)
        assert i["apex_height_m"] > 0.005 and i["supply_energy_J"] > 0
    assert env.core.model == ("compressible" if changes else "paper")


def test_a_refusal_ends_the_episode():
    env = HopperEnv()
    env.reset(seed=0)
    obs, r, terminated, truncated, info = env.step(np.array([2.0], dtype=np.float32))
    assert terminated and "outside" in info["refused"]
    with pytest.raises(ValueError, match="control_period"):
        HopperEnv(control_period=0.0)
