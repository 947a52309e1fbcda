"""The Gymnasium environments: API conformance, determinism, the reward as the game's
integrand, the two-agent zero-sum form and the vector form against single copies."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import saddle
from saddle.envs import QuadTrackEnv, QuadTrackParallelEnv, QuadTrackVectorEnv

SHORT = 0.2  # s: 100 control periods, enough for every property checked here


def test_registered_and_passes_the_env_checker():
    env = gym.make("saddle/QuadTrack-v0", duration=SHORT)
    check_env(env.unwrapped)
    assert env.observation_space.shape == (12,)
    assert env.action_space.shape == (4,)
    env = QuadTrackEnv(observe_reference=True, duration=SHORT)
    check_env(env)
    assert env.observation_space.shape == (24,)


def test_seeded_episodes_are_identical():
    def episode(seed):
        env = QuadTrackEnv(initial_spread=(1.0, 0.5), duration=SHORT)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(50):
            obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 4))
            out.append(np.append(obs, r))
        return np.concatenate(out)

    assert np.array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3), episode(4))


def test_rewards_sum_to_the_game_integrand_and_the_episode_truncates():
    # The learned controller flies (residual, a = 0) against the hover-GARE adversary.
    env = QuadTrackEnv(duration=SHORT, residual=True)
    env.reset(seed=1)
    total, steps = 0.0, 0
    while True:
        _, r, term, trunc, info = env.step(np.zeros(4))
        total += r
        steps += 1
        assert not term
        if trunc:
            break
    assert steps == round(SHORT / env.dt)
    assert info["status"] == "completed"
    assert info["ua_energy"] > 0
    want = -(info["cost_integral"] - env.gamma**2 * info["ua_energy"])
    # 100 terms of a telescoping sum: rounding only.
    assert abs(total - want) <= 1e-12 * abs(want)


def test_a_residual_zero_action_flies_the_scenario_controller():
    # The learned controller of the paper's comparison under the same adversary: a = 0
    # completes the mission start, a policy of full roll torque flips the vehicle.
    env = QuadTrackEnv(residual=True, duration=1.0)
    env.reset(seed=0)
    while True:
        _, _, term, trunc, info = env.step(np.zeros(4))
        if term or trunc:
            break
    assert trunc and info["status"] == "completed"
    env = QuadTrackEnv(duration=5.0, adversary="none")
    env.reset(seed=0)
    for _ in range(2500):
        _, _, term, trunc, info = env.step(np.array([0.0, 1.0, 0.0, 0.0]))
        if term or trunc:
            break
    assert term and info["status"] == "tilt_limit"
    assert info["tilt"] > np.radians(40.0)


def test_bad_actions_name_the_argument():
    env = QuadTrackEnv(duration=SHORT)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action\[2\]"):
        env.step(np.array([0.0, 0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="adversary.kind"):
        QuadTrackEnv(adversary="learned")
    with pytest.raises(ValueError, match="adversary.kind"):
        QuadTrackEnv(adversary="strongest")
    with pytest.raises(ValueError, match="initial_spread"):
        QuadTrackEnv(initial_spread=(-1.0, 0.0))


def test_the_two_agent_form_is_zero_sum():
    env = QuadTrackParallelEnv(duration=SHORT)
    obs, infos = env.reset(seed=2)
    assert set(obs) == {"operator", "adversary"}
    assert env.action_space("adversary").shape == (4,)
    push = np.array([0.5, 0.0, 0.0, 0.0])
    total = 0.0
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step(
            {"operator": np.zeros(4), "adversary": push}
        )
        assert rewards["adversary"] == -rewards["operator"]
        total += rewards["operator"]
    info = infos["operator"]
    assert np.allclose(info["u_a"], push)
    # |u_a|^2 = 0.25 over the whole horizon.
    assert abs(info["ua_energy"] - 0.25 * SHORT) < 1e-12
    want = -(info["cost_integral"] - env.gamma**2 * info["ua_energy"])
    assert abs(total - want) <= 1e-12 * abs(want)


def test_the_vector_env_steps_copies_as_single_envs_do():
    n = 4
    vec = QuadTrackVectorEnv(n, duration=0.02, initial_spread=(0.5, 0.0))
    obs, _ = vec.reset(seed=10)
    assert obs.shape == (n, 12)
    singles = [QuadTrackEnv(duration=0.02, initial_spread=(0.5, 0.0)) for _ in range(n)]
    for i, s in enumerate(singles):
        o, _ = s.reset(seed=10 + i)
        assert np.array_equal(o, obs[i])
    rng = np.random.default_rng(5)
    steps = round(0.02 / vec.dt)
    for k in range(steps):
        a = rng.uniform(-1, 1, (n, 4))
        obs, r, term, trunc, _ = vec.step(a)
        for i, s in enumerate(singles):
            o, ri, te, tr, _ = s.step(a[i])
            assert np.array_equal(o, obs[i]) and ri == r[i] and te == term[i] and tr == trunc[i]
    assert trunc.all()
    obs, r, term, trunc, _ = vec.step(np.zeros((n, 4)))
    assert (r == 0).all() and not term.any() and not trunc.any()
    made = gym.make_vec(
        "saddle/QuadTrack-v0", num_envs=2, vectorization_mode="vector_entry_point", duration=0.02
    )
    o, _ = made.reset(seed=0)
    assert o.shape == (2, 12)


def test_the_example_flies_both_policies(tmp_path):
    import pathlib
    import subprocess
    import sys

    example = pathlib.Path(__file__).parents[2] / "examples" / "fly_env.py"
    out = subprocess.run(
        [sys.executable, str(example), "--duration", "2", "--out", str(tmp_path / "f.png")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    lines = out.splitlines()
    assert lines[0].startswith("learned controller") and " completed " in lines[0]
    assert lines[1].startswith("random policy") and " tilt_limit " in lines[1]
