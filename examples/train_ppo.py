"""Trains stable-baselines3 PPO on the vector observation and plots it against random pushes
and the naive planner.

    pip install ./python stable-baselines3 matplotlib
    python examples/train_ppo.py --steps 40000 --out ppo.png

Needs stable-baselines3 (it pulls torch: gigabytes, which is why CI leaves it out) and
matplotlib. Every --eval-every steps the policy (deterministic) plays --eval-episodes held-out
scenes (seeds from 1,000,000, never trained on); random pushes and the naive planner play the
same scenes once. The plot shows the mean episode return and the share of episodes isolated
against the training steps; --json writes the figures.

The naive planner here reads the same vector observation the policy does: the noise region
nearest a border of the effective workspace, pushed from one brick behind it straight over
that border (the built-in `naive` planner's rule, on the regions rather than on per-brick
estimates).
"""

import argparse
import json
import time

import gymnasium
import numpy as np

import isolate  # noqa: F401  (registers isolate/PushIsolate-v0)

EVAL_SEED = 1_000_000


def make_env(seed):
    def thunk():
        env = gymnasium.make("isolate/PushIsolate-v0", observation="vector")
        env.reset(seed=seed)
        return env

    return thunk


def naive_action(obs):
    """Push the noise region nearest a border straight over it (action units: -1 and 1 are
    the borders)."""
    regions = obs["regions"][: int(obs["region_count"])]
    noise = [r for r in regions if int(round(r[0])) == 2]
    if not noise:
        return np.zeros(4, np.float32)
    best = None
    for r in noise:
        x, y = float(r[1]), float(r[2])
        for dist, d in ((x + 1, (-1, 0)), (1 - x, (1, 0)), (y + 1, (0, -1)), (1 - y, (0, 1))):
            if best is None or dist < best[0]:
                best = (dist, x, y, d)
    _, x, y, (dx, dy) = best
    # One brick behind (a 2x2 brick is about a tenth of a half-width) to the border.
    back = 0.15
    start = (x - dx * back, y - dy * back)
    end = (x + dx * 4, y + dy * 4)
    return np.clip(np.array([*start, *end], np.float32), -1, 1)


def play(policy, episodes):
    """Mean return and the share isolated over `episodes` held-out scenes."""
    env = gymnasium.make("isolate/PushIsolate-v0", observation="vector")
    returns, isolated = [], 0
    for k in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + k)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs, env))
            total += reward
            done = terminated or truncated
        returns.append(total)
        isolated += int(terminated and not info["interest_lost"])
    env.close()
    return float(np.mean(returns)), isolated / episodes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40_000, help="training steps (pushes)")
    ap.add_argument("--envs", type=int, default=2, help="environments stepped together")
    ap.add_argument("--eval-every", type=int, default=5_000)
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="ppo.png", help="the plot")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    t0 = time.time()
    rng = np.random.default_rng(args.seed)
    baselines = {
        "random pushes": play(lambda obs, env: rng.uniform(-1, 1, 4).astype(np.float32), args.eval_episodes),
        "naive planner": play(lambda obs, env: naive_action(obs), args.eval_episodes),
    }
    print({k: {"return": v[0], "isolated": v[1]} for k, v in baselines.items()})

    curve = []

    class Evaluate(BaseCallback):
        def __init__(self):
            super().__init__()
            self.next = 0

        def _on_step(self):
            if self.num_timesteps >= self.next:
                self.next += args.eval_every
                ret, iso = play(
                    lambda obs, env: self.model.predict(obs, deterministic=True)[0],
                    args.eval_episodes,
                )
                curve.append((self.num_timesteps, ret, iso))
                print(f"{self.num_timesteps:7d} steps: return {ret:6.2f}, isolated {iso:.2f}, {time.time() - t0:.0f} s", flush=True)
            return True

    venv = DummyVecEnv([make_env(args.seed + i) for i in range(args.envs)])
    model = PPO("MultiInputPolicy", venv, n_steps=512, batch_size=128, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.steps, callback=Evaluate())
    ret, iso = play(lambda obs, env: model.predict(obs, deterministic=True)[0], args.eval_episodes)
    curve.append((args.steps, ret, iso))
    wall = time.time() - t0
    print(f"done: return {ret:.2f}, isolated {iso:.2f}, {wall:.0f} s")

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    steps = [c[0] for c in curve]
    for ax, k, label in ((axes[0], 1, "mean episode return"), (axes[1], 2, "share isolated")):
        ax.plot(steps, [c[k] for c in curve], "o-", label="PPO")
        for (name, v), style in zip(baselines.items(), ("--", ":")):
            ax.axhline(v[k - 1], linestyle=style, color="grey", label=name)
        ax.set_xlabel("training steps (pushes)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[1].legend(loc="lower right")
    fig.suptitle(f"PPO on observation='vector', {args.eval_episodes} held-out scenes per point ({wall / 60:.0f} min)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"baselines": baselines, "curve": curve, "wall_s": wall, "args": vars(args)}, f, indent=1)


if __name__ == "__main__":
    main()
