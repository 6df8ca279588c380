"""Trains stable-baselines3 PPO on the vector observation and plots it against random pushes
and the naive planner.

    pip install ./python stable-baselines3 matplotlib
    python examples/train_ppo.py --steps 30000 --out ppo.png

Needs stable-baselines3 (it pulls torch: gigabytes, which is why CI leaves it out) and
matplotlib. Every --eval-every steps the policy (deterministic) plays --eval-episodes held-out
scenes (seeds from 1,000,000, never trained on); the baselines play the same scenes once. The
plot shows the mean episode return and the share of episodes isolated against the training
steps; --json writes the figures.

--action region (the default) trains on `RegionPushes`, a wrapper that makes the action a
choice of one of the first 8 regions the observation lists and one of four directions
(Discrete(32)): the region is pushed from behind straight towards that border, over it. The
environment's own action (--action raw: a push's start and end, Box(-1, 1, (4,))) leaves the
policy to learn to aim a push at a region from its coordinates; in 12,000 steps it had not
begun to (docs/python.md gives the figures).

The baselines: random pushes in the environment's own action space, random region pushes,
and the naive planner's rule on the same observation (the noise region nearest a border,
pushed straight over it).
"""

import argparse
import json
import time

import gymnasium
import numpy as np

import isolate  # noqa: F401  (registers isolate/PushIsolate-v0)

EVAL_SEED = 1_000_000


def make_env(seed, action):
    def thunk():
        env = make(action)
        env.reset(seed=seed)
        return env

    return thunk


# Directions a region push can take, in the action's units: -x, +x, -y, +y.
DIRECTIONS = ((-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0))
# Regions a region push chooses from (the observation's first rows).
REGIONS = 8
# How far behind a region's centre a push starts, in the action's units (half the effective
# workspace's width or depth: a 2x2 brick is about 0.15 of it).
BEHIND = 0.2


def region_push(obs, k, d):
    """The environment's action that pushes region `k` of the observation towards direction
    `d` over the border; a push of no length where there is no such region."""
    if k >= int(obs["region_count"]):
        return np.zeros(4, np.float32)
    x, y = float(obs["regions"][k][1]), float(obs["regions"][k][2])
    dx, dy = DIRECTIONS[d]
    push = [x - dx * BEHIND, y - dy * BEHIND, x + dx * 4, y + dy * 4]
    return np.clip(np.array(push, np.float32), -1, 1)


class RegionPushes(gymnasium.Wrapper):
    """The action a choice of region and direction, Discrete(REGIONS * 4): action
    `4 * k + d` pushes region `k` towards direction `d` (-x, +x, -y, +y)."""

    def __init__(self, env):
        super().__init__(env)
        self.action_space = gymnasium.spaces.Discrete(REGIONS * len(DIRECTIONS))
        self._obs = None

    def reset(self, **kwargs):
        self._obs, info = self.env.reset(**kwargs)
        return self._obs, info

    def step(self, action):
        k, d = divmod(int(np.asarray(action).reshape(-1)[0]), len(DIRECTIONS))
        self._obs, *rest = self.env.step(region_push(self._obs, k, d))
        return (self._obs, *rest)


def naive_choice(obs):
    """The naive planner's rule as a region push: the noise region nearest a border, towards
    that border."""
    best = None
    for k in range(min(int(obs["region_count"]), REGIONS)):
        r = obs["regions"][k]
        if int(round(float(r[0]))) != 2:
            continue
        x, y = float(r[1]), float(r[2])
        for d, dist in enumerate((x + 1, 1 - x, y + 1, 1 - y)):
            if best is None or dist < best[0]:
                best = (dist, 4 * k + d)
    return 0 if best is None else best[1]


def make(action):
    env = gymnasium.make("isolate/PushIsolate-v0", observation="vector")
    return RegionPushes(env) if action == "region" else env


def play(policy, episodes, action):
    """Mean return and the share isolated over `episodes` held-out scenes."""
    env = make(action)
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
    ap.add_argument("--steps", type=int, default=30_000, help="training steps (pushes)")
    ap.add_argument("--envs", type=int, default=2, help="environments stepped together")
    ap.add_argument("--eval-every", type=int, default=5_000)
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="ppo.png", help="the plot")
    ap.add_argument("--json", help="also write the figures here")
    ap.add_argument("--action", choices=("region", "raw"), default="region")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    t0 = time.time()
    rng = np.random.default_rng(args.seed)
    n = args.eval_episodes
    baselines = {
        "random pushes": play(lambda obs, env: rng.uniform(-1, 1, 4).astype(np.float32), n, "raw"),
        "random region pushes": play(lambda obs, env: int(rng.integers(REGIONS * 4)), n, "region"),
        "naive planner": play(lambda obs, env: naive_choice(obs), n, "region"),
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
                    args.action,
                )
                curve.append((self.num_timesteps, ret, iso))
                print(f"{self.num_timesteps:7d} steps: return {ret:6.2f}, isolated {iso:.2f}, {time.time() - t0:.0f} s", flush=True)
            return True

    venv = DummyVecEnv([make_env(args.seed + i, args.action) for i in range(args.envs)])
    model = PPO("MultiInputPolicy", venv, n_steps=512, batch_size=128, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.steps, callback=Evaluate())
    ret, iso = play(lambda obs, env: model.predict(obs, deterministic=True)[0], n, args.action)
    curve.append((args.steps, ret, iso))
    wall = time.time() - t0
    print(f"done: return {ret:.2f}, isolated {iso:.2f}, {wall:.0f} s")

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    steps = [c[0] for c in curve]
    for ax, k, label in ((axes[0], 1, "mean episode return"), (axes[1], 2, "share isolated")):
        ax.plot(steps, [c[k] for c in curve], "o-", label="PPO")
        for (name, v), style in zip(baselines.items(), ("--", "-.", ":")):
            ax.axhline(v[k - 1], linestyle=style, color="grey", label=name)
        ax.set_xlabel("training steps (pushes)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[1].legend(loc="lower right")
    fig.suptitle(f"PPO ({args.action} actions) on observation='vector', {n} held-out scenes a point, {wall / 60:.0f} min")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"baselines": baselines, "curve": curve, "wall_s": wall, "args": vars(args)}, f, indent=1)


if __name__ == "__main__":
    main()
