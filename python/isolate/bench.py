"""Steps per second from Python beside the Rust loop, measured in the same run:

    python -m isolate.bench [--steps 200] [--runs 3] [--size 128] [--adapter auto] [--json]

Three loops take the same random pushes (seeded) over the paper's ten configurations, the
next one after each episode that ends: the gymnasium environment (``PushIsolateEnv``), the
vector environment with 2 worlds (each world its own pushes; its rate counts the steps of
both), the gymnasium environment with ``observation="vector"`` (no views rendered), and the
Rust loop under them (``env_steps`` in ``python/src/steps.rs``: the same environment
stepped from Rust, the same pushes). Each runs ``--runs`` times, alternating; the figures
are medians.
"""

import argparse
import json
import statistics
import sys
import time

import numpy as np

from . import _isolate
from .env import PushIsolateEnv, env_settings
from .scenes import paper_scene
from .vector import VectorEnv


def python_env(scenes, actions, size, adapter, observation="pixels"):
    env = PushIsolateEnv(size=size, adapter=adapter, observation=observation)
    k = 0
    t0 = time.perf_counter()
    env.reset(options={"scene": scenes[k]})
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            k += 1
            env.reset(options={"scene": scenes[k % len(scenes)]})
    return len(actions) / (time.perf_counter() - t0)


class _CyclingVectorEnv(VectorEnv):
    """World i starts on scene i and moves on through the list, n scenes at a time."""

    def __init__(self, scenes, **kw):
        super().__init__(**kw)
        self._list = scenes
        self._next = list(range(self.num_envs))

    def _scene(self, i, options):
        text = self._list[self._next[i] % len(self._list)]
        self._next[i] += self.num_envs
        return text


def vector_env(scenes, actions, size, adapter, n=2):
    """Pushes per second (autoreset steps, which push nothing, not counted)."""
    venv = _CyclingVectorEnv(scenes, num_envs=n, size=size, adapter=adapter)
    t0 = time.perf_counter()
    venv.reset()
    pushes = 0
    for t in range(len(actions) // n):
        pushes += int((~venv._done).sum())
        venv.step(actions[t * n : (t + 1) * n])
    return pushes / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m isolate.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--adapter", choices=("auto", "gpu", "software"), default="auto")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.steps < 2 or args.runs < 1:
        ap.error("--steps must be at least 2 and --runs at least 1")
    scenes = [paper_scene(k) for k in range(1, 11)]
    actions = np.random.default_rng(args.seed).uniform(-1, 1, (args.steps, 4)).astype(np.float32)
    as_lists = [list(map(float, a)) for a in actions]
    # A warm-up of each, then alternating timed runs.
    settings = env_settings(size=args.size, adapter=args.adapter)
    python_env(scenes, actions[:5], args.size, args.adapter)
    _isolate.bench_rust_steps(scenes, as_lists[:5], settings)
    rust, py, vec, py_vector = [], [], [], []
    for _ in range(args.runs):
        rust.append(_isolate.bench_rust_steps(scenes, as_lists, settings)["steps_per_s"])
        py.append(python_env(scenes, actions, args.size, args.adapter))
        vec.append(vector_env(scenes, actions, args.size, args.adapter))
        py_vector.append(python_env(scenes, actions, args.size, args.adapter, "vector"))
    env = PushIsolateEnv(size=args.size, adapter=args.adapter)
    report = {
        "format": "isolate-bench/1",
        "bench": "python-env",
        "steps": args.steps,
        "runs": args.runs,
        "size_px": args.size,
        "adapter": env._env.adapter(),
        "rust_steps_per_s": statistics.median(rust),
        "python_env_steps_per_s": statistics.median(py),
        "vector_env_2_steps_per_s": statistics.median(vec),
        "python_env_vector_observation_steps_per_s": statistics.median(py_vector),
        "python_over_rust": statistics.median(py) / statistics.median(rust),
        "vector_over_single": statistics.median(vec) / statistics.median(py),
        "all_runs": {"rust": rust, "python_env": py, "vector_env_2": vec, "python_env_vector_observation": py_vector},
    }
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
    else:
        print(f"adapter: {report['adapter']}; {args.steps} random pushes at {args.size} px, medians of {args.runs} runs")
        print(f"Rust loop             {report['rust_steps_per_s']:8.1f} steps/s")
        print(f"PushIsolateEnv        {report['python_env_steps_per_s']:8.1f} steps/s  ({100 * report['python_over_rust']:.0f} % of the Rust loop)")
        print(f"VectorEnv, 2 worlds   {report['vector_env_2_steps_per_s']:8.1f} steps/s  ({report['vector_over_single']:.2f}x the single env)")
        print(f"PushIsolateEnv, observation='vector' {report['python_env_vector_observation_steps_per_s']:8.1f} steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
