"""Per-step cost of the Gymnasium environment against the Rust step it wraps, and the
vector environment's throughput, measured in one process (a bench, not a test).

    pip install ./crates/saddle-py gymnasium
    python crates/saddle-py/bench/bench_env.py [--steps N] [--repeats R]

Every figure is the best of R repeats (the machines are shared; the best is the least
disturbed). The Rust step is ``_Env.repeat``: N periods in one call, no Python between them.
The overhead is the Python step's time minus the Rust step's, per step. The scenario is the
paper's mission flown by the saturated LQR baseline under the hover-GARE adversary, with the
action as a residual on it (zero actions), so no episode ends inside a timing.
"""

import argparse
import time

import numpy as np

import saddle  # noqa: F401  (registers the environments)
from saddle import _saddle
from saddle.envs import QuadTrackEnv, QuadTrackVectorEnv


SCENARIO = "paper/cmp_lqr"


def best(f, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--num-envs", type=int, default=64)
    args = ap.parse_args()
    n, reps = args.steps, args.repeats
    # A horizon longer than any loop below, so no episode ends inside a timing.
    horizon = 2.0 * n * 0.002 + 1.0
    a = np.zeros(4)

    # The paper's mission flown by the saturated LQR under the hover-GARE adversary, the
    # action correcting it (residual): a = 0 keeps every episode alive for the whole loop.
    kw = dict(residual=True, duration=horizon)
    raw = _saddle._Env(SCENARIO, **kw)

    def rust():
        raw.reset(0)
        _, k = raw.repeat([0.0, 0.0, 0.0, 0.0], n)
        assert k == n

    def binding():
        raw.reset(0)
        step = raw.step
        for _ in range(n):
            step(a)

    env = QuadTrackEnv(SCENARIO, **kw)

    def gym_step():
        env.reset(seed=0)
        step = env.step
        for _ in range(n):
            step(a)

    t_rust = best(rust, reps) / n
    t_bind = best(binding, reps) / n
    t_gym = best(gym_step, reps) / n
    print(f"Rust step (one call, N = {n}):      {t_rust * 1e6:8.2f} us")
    print(f"binding step (_Env.step):            {t_bind * 1e6:8.2f} us  overhead {1e6 * (t_bind - t_rust):.2f} us")
    print(f"Gymnasium step (QuadTrackEnv.step):  {t_gym * 1e6:8.2f} us  overhead {1e6 * (t_gym - t_rust):.2f} us")

    m = args.num_envs
    vec = QuadTrackVectorEnv(m, SCENARIO, **kw)
    steps = max(1, n // m)
    actions = np.zeros((m, 4))

    def vector():
        vec.reset(seed=0)
        for _ in range(steps):
            vec.step(actions)

    t_vec = best(vector, reps)
    rate = m * steps / t_vec
    print(f"vector env, {m} vehicles:            {rate:10.0f} vehicle-steps/s ({t_vec / steps * 1e6:.1f} us per batch step)")
    print(f"single env through Gymnasium:        {1.0 / t_gym:10.0f} steps/s")


if __name__ == "__main__":
    main()
