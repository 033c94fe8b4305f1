"""The robot world as a gymnasium environment: ``mba/RobotWorld-v0``.

Registered when :mod:`sim.world` is imported::

    import gymnasium, sim.world
    env = gymnasium.make("mba/RobotWorld-v0", scenario="two_rooms")
    # or, without importing sim.world first:
    env = gymnasium.make("sim.world:mba/RobotWorld-v0")

Observation: ``Box(11,)`` float32 = the eight range readings A..H (cm, 0-660), the goal
angle alpha (degrees, -180..180, > 0 = goal on the left), the goal distance (cm, 0 to
the world's diagonal) and the front-wheel angle phi (degrees, -40..40, > 0 = right).

Action: ``Box(-1, 1, (1,))`` float32 = the steering command y of eq. (14); the wheel
turns by ``5 y`` degrees per step. While the backward model reverses, the action is
ignored (``info["learning_paused"]`` says so beforehand, ``info["reversing"]`` after).

Reward: progress towards the goal, ``clip((GD_before - GD_after) / step_length, -1, 1)``,
minus 1 on a bump, plus 10 on reaching the goal. ``terminated`` = goal reached;
``truncated`` = the scenario's ``max_steps`` (or ``max_steps=``) used up.

Seeding follows gymnasium's ``cartpole.py``: ``reset(seed=...)`` seeds ``self.np_random``,
which the world uses for start jitter, sensor noise and dropout.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .world import World

__all__ = ["RobotWorldEnv", "OBS_NAMES"]

#: Meaning of each observation component.
OBS_NAMES = ("A", "B", "C", "D", "E", "F", "G", "H", "alpha", "goal_distance", "phi")


class RobotWorldEnv(gym.Env):
    """Gymnasium environment of :class:`sim.world.world.World`.

    Parameters
    ----------
    scenario : str, os.PathLike or Scenario
        Built-in name or scenario file; default ``"two_rooms"``.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"`` renders frames with pillow.
    bump_mode : {None, "backward", "rewind", "none"}
        Default: the scenario's.
    start_jitter : (float, float)
        Random start offset (cm, degrees) drawn at each reset.
    max_steps : int, optional
        Episode length; default: the scenario's ``max_steps``.
    **world_kwargs
        Passed to :class:`World` (``robot``, ``sensors``, ``min_backup_steps`` ...).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 7}

    def __init__(self, scenario="two_rooms", render_mode=None, bump_mode=None,
                 start_jitter=(10.0, 5.0), max_steps=None, **world_kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not supported; "
                             f"allowed: {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.world = World(scenario, bump_mode=bump_mode, start_jitter=start_jitter,
                           max_steps=max_steps, rng=np.random.default_rng(), **world_kwargs)
        sp = self.world.sensor_params
        w, h = self.world.scenario.size
        self._gd_max = float(math.hypot(w, h))
        phi_max = self.world.params.phi_max
        low = np.array([0.0] * 8 + [-180.0, 0.0, -phi_max], dtype=np.float32)
        high = np.array([sp.r_max] * 8 + [180.0, self._gd_max, phi_max], dtype=np.float32)
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float32)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(1,), dtype=np.float32)
        self._low = low
        self._high = high
        self._last = None
        self._renderer = None

    def _obs(self, info):
        obs = np.empty(11, dtype=np.float32)
        obs[:8] = info.readings
        obs[8] = info.alpha
        obs[9] = info.goal_distance
        obs[10] = info.phi
        return np.clip(obs, self._low, self._high)

    @staticmethod
    def _info(info):
        d = info.as_dict()
        d.pop("readings")
        return d

    def reset(self, *, seed=None, options=None):
        """Start an episode; see :meth:`gymnasium.Env.reset`."""
        super().reset(seed=seed)
        info = self.world.reset(rng=self.np_random)
        self._last = info
        return self._obs(info), self._info(info)

    def step(self, action):
        """One control period; see :meth:`gymnasium.Env.step`."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        y = float(np.clip(a[0], -1.0, 1.0))
        before = self._last.goal_distance
        info = self.world.step(y)
        self._last = info
        step_len = self.world.params.step_length
        reward = float(np.clip((before - info.goal_distance) / step_len, -1.0, 1.0))
        if info.bumped:
            reward -= 1.0
        if info.reached_goal:
            reward += 10.0
        terminated = bool(info.reached_goal)
        truncated = bool(info.done and not info.reached_goal)
        return self._obs(info), reward, terminated, truncated, self._info(info)

    def render(self):
        """An RGB frame (H, W, 3) uint8 when ``render_mode == "rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        from .plot import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.world.scenario, self.world.params)
        traj = self.world.trajectory
        x, y, _ = self.world.pose
        pose = (x, y, math.radians(self.world.pose[2]))
        return np.asarray(self._renderer.frame(pose, track=traj[::3]), dtype=np.uint8)

    def close(self):
        self._renderer = None
