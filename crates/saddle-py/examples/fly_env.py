"""Fly the tracking environment twice: with the learned controller (``residual=True`` and
zero actions: the scenario's controller flies, the action would correct it) and with a
uniformly random policy, and plot the position error of both (matplotlib, if installed).

    pip install ./crates/saddle-py gymnasium matplotlib
    python crates/saddle-py/examples/fly_env.py [--duration 10] [--out fly_env.png]
"""

import argparse

import numpy as np

from saddle.envs import QuadTrackEnv


def episode(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    t, err, total = [0.0], [np.linalg.norm(obs[:3])], 0.0
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        total += r
        t.append(info["t"])
        err.append(np.linalg.norm(obs[:3]))
        if terminated or truncated:
            return np.array(t), np.array(err), total, info["status"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--out", default="fly_env.png")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    learned = QuadTrackEnv(residual=True, duration=args.duration)
    free = QuadTrackEnv(duration=args.duration)
    runs = {
        "learned controller": episode(learned, lambda o: np.zeros(4), seed=0),
        "random policy": episode(free, lambda o: rng.uniform(-1, 1, 4), seed=0),
    }
    for name, (t, err, total, status) in runs.items():
        print(f"{name:20s} {status:9s} t = {t[-1]:6.2f} s  final |e_pos| = {err[-1]:8.3f} m  return = {total:.4g}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, (t, err, _, status) in runs.items():
        ax.plot(t, err, label=f"{name} ({status})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|position error| (m)")
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
