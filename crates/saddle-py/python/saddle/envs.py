"""Gymnasium environments of the adversarial quadrotor tracking game.

``saddle/QuadTrack-v0`` (:class:`QuadTrackEnv`) is the paper's tracking task: the main
mission (circle of 5 m at 24 m altitude, start 24.5 m away at rest, 40 degree tilt limit,
gamma = 4, Q = I12, R = I4) against the hover-GARE worst-case adversary of the paper's
comparison, one control period (2 ms) per step, truncated at the scenario's duration.

- Observation: the 12-state tracking error ``e = [X - X_d; V - V_d]`` (m, rad, m/s, rad/s;
  NED, ZYX Euler angles in the order psi, theta, phi) of the state the controller sees, and
  with ``observe_reference=True`` the reference ``[X_d; V_d]`` after it (24 numbers).
- Action: the operator's correction ``u_o`` in units of its saturation bounds, in [-1, 1]^4
  (thrust, roll, pitch, yaw torque): ``u = u_d + ubar * a``. ``ubar`` is the scenario's
  ``controller.input_bound``, else the vehicle's authority about hover (``env.input_bound``).
  With ``residual=True`` the action corrects the scenario's own controller (``a = 0`` flies it).
- Adversary: the scenario's (``adversary="none" | "worst_case_gare" | "learned"``, the last
  needing ``residual=True``; signals, gusts and measurement attacks come with the scenario
  file), or the caller's in the two-agent :class:`QuadTrackParallelEnv`.
- Reward: ``-(Q(e) + R_s(u_o) - gamma^2 |u_a|^2) dt`` integrated over the period, the game's
  integrand (eqs 14-16).
- Terminated when the tilt exceeds the scenario's ``controller.tilt_limit_deg`` (40 degrees),
  when the loop's divergence checks fire (speed, rates, position error, non-finite state) or
  when the vehicle crashes (``info["status"]``: "tilt_limit", "diverged", "crashed");
  truncated at the horizon ("completed").
- ``reset(seed=s)`` is deterministic: the scenario's noise streams and the start drawn within
  ``initial_spread`` come from ``s``.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - exercised only without gymnasium
    raise ImportError("saddle.envs needs gymnasium: pip install gymnasium") from e

from . import _saddle

DEFAULT_SCENARIO = "paper/cmp_learned"


def _obs_space(n: int) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)


class QuadTrackEnv(gym.Env):
    """The tracking game for one vehicle; see the module docstring.

    ``scenario`` is a path to a scenario file or a shipped name (``"paper/main"``);
    ``duration`` (s) overrides its horizon; ``adversary`` its adversary kind.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Any = DEFAULT_SCENARIO,
        *,
        adversary: Optional[str] = None,
        residual: bool = False,
        observe_reference: bool = False,
        initial_spread: tuple = (0.0, 0.0),
        duration: Optional[float] = None,
    ):
        self._env = _saddle._Env(
            scenario,
            observe_reference=observe_reference,
            residual=residual,
            agent_adversary=False,
            initial_spread=tuple(initial_spread),
            adversary=adversary,
            duration=duration,
        )
        self.observation_space = _obs_space(self._env.observation_len)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64)
        self.dt = self._env.dt
        self.gamma = self._env.gamma
        self.input_bound = np.array(self._env.input_bound)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs = self._env.reset(seed)
        return obs, self._env.info()

    def step(self, action):
        a = np.ascontiguousarray(action, dtype=np.float64).reshape(-1)
        obs, reward, terminated, truncated = self._env.step(a)
        return obs, reward, terminated, truncated, self._env.info()


class QuadTrackParallelEnv:
    """The two-agent form for adversarial training, in PettingZoo's parallel API: agents
    ``"operator"`` (action in [-1, 1]^4 as in :class:`QuadTrackEnv`) and ``"adversary"``
    (``u_a`` in SI units in the adversary map's channels: thrust N and torques N m for the
    actuator-matched map, 4 numbers; force N and torque N m for ``force_torque``, 6), with
    zero-sum rewards (the adversary's is the operator's negative). The scenario's signals,
    gusts and ``adversary.max_norm`` still apply; its adversary kind is replaced.
    """

    metadata = {"name": "saddle_quad_track_v0", "render_modes": []}
    possible_agents = ["operator", "adversary"]

    def __init__(
        self,
        scenario: Any = DEFAULT_SCENARIO,
        *,
        residual: bool = False,
        observe_reference: bool = False,
        initial_spread: tuple = (0.0, 0.0),
        duration: Optional[float] = None,
    ):
        self._env = _saddle._Env(
            scenario,
            observe_reference=observe_reference,
            residual=residual,
            agent_adversary=True,
            initial_spread=tuple(initial_spread),
            adversary="none",
            duration=duration,
        )
        obs = _obs_space(self._env.observation_len)
        self._observation_spaces = {a: obs for a in self.possible_agents}
        self._action_spaces = {
            "operator": spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64),
            "adversary": spaces.Box(
                -np.inf, np.inf, shape=(self._env.adversary_len,), dtype=np.float64
            ),
        }
        self.agents: list = []
        self.gamma = self._env.gamma
        self.dt = self._env.dt

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_spaces[agent]

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        obs = self._env.reset(seed)
        self.agents = list(self.possible_agents)
        info = self._env.info()
        return {a: obs for a in self.agents}, {a: dict(info) for a in self.agents}

    def step(self, actions: dict):
        u_o = np.ascontiguousarray(actions["operator"], dtype=np.float64).reshape(-1)
        u_a = np.ascontiguousarray(actions["adversary"], dtype=np.float64).reshape(-1)
        obs, reward, terminated, truncated = self._env.step(u_o, u_a)
        info = self._env.info()
        rewards = {"operator": reward, "adversary": -reward}
        agents = self.agents
        if terminated or truncated:
            self.agents = []
        return (
            {a: obs for a in agents},
            rewards,
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            {a: dict(info) for a in agents},
        )


class QuadTrackVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` copies of :class:`QuadTrackEnv` stepped in one Rust call, with
    Gymnasium's next-step autoreset: the step after an episode ended resets that copy (its
    action ignored, reward 0) and returns its first observation. ``reset(seed=s)`` seeds copy
    ``i`` with ``s + i``.
    """

    metadata = {"render_modes": [], "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: Any = DEFAULT_SCENARIO,
        *,
        adversary: Optional[str] = None,
        residual: bool = False,
        observe_reference: bool = False,
        initial_spread: tuple = (0.0, 0.0),
        duration: Optional[float] = None,
    ):
        self._env = _saddle._VecEnv(
            scenario,
            num_envs,
            observe_reference=observe_reference,
            residual=residual,
            agent_adversary=False,
            initial_spread=tuple(initial_spread),
            adversary=adversary,
            duration=duration,
        )
        self.num_envs = num_envs
        self.single_observation_space = _obs_space(self._env.observation_len)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self.dt = self._env.dt
        self.gamma = self._env.gamma

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
        return self._env.reset(seed), {}

    def step(self, actions):
        a = np.ascontiguousarray(actions, dtype=np.float64).reshape(self.num_envs, 4)
        obs, rewards, terminated, truncated = self._env.step(a)
        return obs, rewards, terminated, truncated, {}


def register() -> None:
    """Registers ``saddle/QuadTrack-v0`` (also for ``gymnasium.make_vec`` with
    ``vectorization_mode="vector_entry_point"``); called on ``import saddle``."""
    if "saddle/QuadTrack-v0" not in gym.registry:
        gym.register(
            id="saddle/QuadTrack-v0",
            entry_point="saddle.envs:QuadTrackEnv",
            vector_entry_point="saddle.envs:QuadTrackVectorEnv",
            disable_env_checker=False,
        )
