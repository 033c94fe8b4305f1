"""The gymnasium environment mba/RobotWorld-v0."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim.world
from sim.world.gym_env import OBS_NAMES, RobotWorldEnv


def test_registered_on_import():
    assert sim.world.GYM_ENV_ID == "mba/RobotWorld-v0"
    assert "mba/RobotWorld-v0" in gymnasium.registry
    env = gymnasium.make("mba/RobotWorld-v0")
    assert isinstance(env.unwrapped, RobotWorldEnv)
    env.close()
    env = gymnasium.make("sim.world:mba/RobotWorld-v0", scenario="open_place")
    assert env.unwrapped.world.scenario.name == "open_place"
    env.close()


@pytest.mark.parametrize("scenario", ["two_rooms", "open_place"])
def test_passes_the_env_checker(scenario):
    env = gymnasium.make("mba/RobotWorld-v0", scenario=scenario)
    check_env(env.unwrapped)  # the checker also tries render_mode="rgb_array" via the spec
    env.close()


def test_spaces_are_as_documented():
    env = RobotWorldEnv()
    assert env.action_space.shape == (1,)
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0
    assert env.observation_space.shape == (11,) == (len(OBS_NAMES),)
    assert env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    w = env.unwrapped.world.observe()
    assert np.allclose(obs[:8], w.readings) and obs[8] == pytest.approx(w.alpha, abs=1e-4)
    assert obs[9] == pytest.approx(w.goal_distance, rel=1e-6) and obs[10] == w.phi
    obs, r, term, trunc, info = env.step(np.array([1.0], dtype=np.float32))
    assert obs[10] == 5.0 and not term and not trunc
    assert set(info) >= {"bumped", "learning_paused", "rewound", "reversing", "reached_goal"}


def rollout(env, seed, n=300):
    rng = np.random.default_rng(7)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for _ in range(n):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards)


def test_same_seed_is_deterministic():
    kw = dict(scenario="simple_workspace")
    a, ra = rollout(RobotWorldEnv(**kw), 42)
    b, rb = rollout(RobotWorldEnv(**kw), 42)
    c, _ = rollout(RobotWorldEnv(**kw), 43)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    assert not np.array_equal(a[0], c[0])  # start jitter follows the seed


def test_goal_gives_termination_and_bonus():
    env = RobotWorldEnv(scenario="open_place", start_jitter=(0.0, 0.0))
    obs, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(500):
        alpha, phi = obs[8], obs[10]
        y = -np.sign(alpha + phi)
        obs, r, term, trunc, info = env.step(np.array([y], dtype=np.float32))
        total += r
        if term or trunc:
            break
    assert term and not trunc and info["reached_goal"]
    assert r > 9.0 and total > 10.0


def test_truncation_at_max_steps():
    env = RobotWorldEnv(scenario="open_place", max_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
    assert trunc and not term


def test_render_rgb_array():
    env = RobotWorldEnv(scenario="corridor", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(1, dtype=np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert RobotWorldEnv(scenario="corridor").render() is None
