#!/usr/bin/env python3
"""Train a hover policy with Stable-Baselines3 PPO on CPU (not part of the tests).

    python crates/quad-py/examples/ppo_hover.py --budget 600    # 10 min of training
    python crates/quad-py/examples/ppo_hover.py --smoke         # seconds: the test's version

Needs quadctl[gym], stable-baselines3 and torch (CPU is enough). The task is
``quadctl/Hover-v0`` with collective thrust and body-rate actions (CTBR,
through the rate loop at 1 kHz), environment steps at 100 Hz, episodes of
3 s, starts within +-0.5 m (0.25 m in z), +-0.5 m/s, +-0.3 rad tilt, any
yaw, +-0.5 rad/s, mass +-10 % and 0.5 m/s wind. Training stops at
``--budget`` seconds of wall-clock time. Then the deterministic policy
flies ``--episodes`` new episodes (other seeds); an episode succeeds if it
lasts the whole 3 s (no crash or divergence) and ends within 0.2 m of the
hover point. The script prints the success rate, the wall time and the
number of environment steps trained on.

Measured here (2 shared cores, load average 7 to 9, 8 environments,
seed 0): ``--budget 420`` trained 606,824 steps in 420 s and succeeded
in 98 % of 100 episodes (all 100 flew the whole 3 s, median final
distance 0.04 m). With the earlier reward ``1 - cost``, which goes
negative far from the hover point, the same run learned to end episodes
early (23 of 100 survived, 0 % success): the reward is now positive.
"""

from __future__ import annotations

import argparse
import time
from typing import List, NamedTuple

import numpy as np

from quadctl.gym import QuadEnv

ENV_KW = dict(
    task="hover",
    action="ctbr",
    episode_duration=3.0,
    start={"position": [0.5, 0.5, 0.25], "velocity": 0.5, "tilt": 0.3, "rates": 0.5},
    dispersion={"mass": 0.1, "wind": 0.5},
)


class Outcome(NamedTuple):
    """What a run of :func:`main` did (a named tuple, not a dataclass: the
    test loads this file without registering it as a module)."""

    rate: float
    """Success rate of the evaluation episodes."""
    steps: int
    """Environment steps trained on."""
    wall: float
    """Training wall-clock time, s."""
    lengths: List[int]
    """Environment steps of each evaluation episode."""
    updates: int
    """Gradient updates PPO made."""
    initial: np.ndarray
    """The policy's parameters before training, flattened."""
    final: np.ndarray
    """The policy's parameters after training, flattened."""


def parameters(model):
    """The policy's parameters, flattened into one float64 array."""
    return np.concatenate(
        [p.detach().cpu().numpy().ravel() for p in model.policy.parameters()]
    ).astype(np.float64)


def evaluate(model, episodes, seed):
    """Success rate and the length (steps) of each episode."""
    env = QuadEnv(**ENV_KW)
    ok = survived = 0
    errors = []
    lengths = []
    for e in range(episodes):
        obs, _ = env.reset(seed=seed + e)
        n = 0
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, term, trunc, info = env.step(action)
            n += 1
            if term or trunc:
                break
        lengths.append(n)
        survived += int(trunc and not term)
        if trunc and not term:
            errors.append(float(np.linalg.norm(obs[:3])))
        ok += int(trunc and not term and np.linalg.norm(obs[:3]) < 0.2)
    med = f"{np.median(errors):.2f} m" if errors else "n/a"
    print(f"survived {survived}/{episodes} episodes; median final distance of those {med}")
    return ok / episodes, lengths


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=600.0, help="training wall-clock budget, s")
    ap.add_argument("--envs", type=int, default=8, help="parallel environments")
    ap.add_argument("--episodes", type=int, default=100, help="evaluation episodes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--smoke", action="store_true", help="a few hundred steps, 2 evaluation episodes")
    args = ap.parse_args(argv)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    budget = 5.0 if args.smoke else args.budget

    n_steps = 64 if args.smoke else 512
    # The smoke version always trains on two rollouts (two PPO updates),
    # however slow the machine, so that its test can check the update.
    floor = 2 * n_steps * args.envs if args.smoke else 0

    class Budget(BaseCallback):
        def _on_step(self):
            return self.num_timesteps <= floor or time.perf_counter() - t0 < budget

    venv = make_vec_env(lambda: QuadEnv(**ENV_KW), n_envs=args.envs, seed=args.seed)
    model = PPO(
        "MlpPolicy", venv, n_steps=n_steps,
        batch_size=min(256, n_steps * args.envs), learning_rate=3e-4,
        gamma=0.99, gae_lambda=0.95, ent_coef=0.0, seed=args.seed, verbose=0,
        policy_kwargs=dict(net_arch=[64, 64]),
    )
    initial = parameters(model)
    t0 = time.perf_counter()
    model.learn(total_timesteps=10**9, callback=Budget())
    wall = time.perf_counter() - t0
    episodes = 2 if args.smoke else args.episodes
    rate, lengths = evaluate(model, episodes, seed=10_000 + args.seed)
    print(f"trained {model.num_timesteps} steps in {wall:.0f} s; success {rate:.0%} of {episodes} episodes")
    return Outcome(rate, model.num_timesteps, wall, lengths, model._n_updates, initial, parameters(model))


if __name__ == "__main__":
    main()
