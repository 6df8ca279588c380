"""The Python entry points tried as a hostile user would: actions, planners, scenes, files,
signals. Every refusal is a Python exception of the expected type, quickly, with what is
wrong."""

import json
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import isolate
from naive import naive


def test_ten_thousand_random_actions_with_corners_and_zero_length_pushes_never_raise():
    env = isolate.VectorEnv(num_envs=2, size=32)
    rng = np.random.default_rng(7)
    env.reset(seed=3)
    corners = np.array([-1.0, 1.0], np.float32)
    kinds = set()
    for step in range(5000):
        a = rng.uniform(-1.5, 1.5, (2, 4)).astype(np.float32)
        r = step % 5
        if r == 0:
            a[:, 2:] = a[:, :2]  # start equal to end
        elif r == 1:
            a = rng.choice(corners, (2, 4)).astype(np.float32)  # corners, often equal
        elif r == 2:
            a[:, :2] = a[:, 2:] = rng.choice(corners, 2)  # two clipped coordinates at a corner
        _, rewards, _, _, infos = env.step(a)
        assert np.all(np.isfinite(rewards))
        kinds.update(k for k in infos.get("kind", []) if k)
    assert "empty" in kinds, kinds


def test_a_zero_length_push_sweeps_nothing_and_is_charged_its_time():
    env = isolate.Env()
    env.reset(options={"scene": "paper-01"})
    _, reward, _, _, info = env.step([0.0, 0.0, 0.0, 0.0])
    assert info["kind"] in ("empty", "lost", "missed"), info
    assert info["noise_removed"] == 0 and not info["interest_moved"]
    assert info["robot_time_s"] > 0 and reward < 0


def test_non_finite_actions_are_a_value_error():
    env = isolate.Env(size=32)
    env.reset(seed=0)
    for bad in ([0, 0, -np.inf, 0.5], [np.nan, 0, 0, 0], [0, 0, 0, np.inf]):
        with pytest.raises(ValueError, match="finite"):
            env.step(bad)
    venv = isolate.VectorEnv(num_envs=2, size=32)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        venv.step([[0, 0, 0.5, 0.5], [np.nan, 0, 0, 0]])


def test_a_step_after_the_end_is_refused_and_pays_nothing():
    env = isolate.Env(size=32, cap_per_noise=1)
    env.reset(options={"scene": "paper-01"})
    done = False
    for _ in range(100):
        _, _, terminated, truncated, _ = env.step([0.9, 0.9, 0.95, 0.95])
        if terminated or truncated:
            done = True
            break
    assert done
    with pytest.raises(RuntimeError, match="reset"):
        env.step([0.0, 0.0, 0.5, 0.5])
    env.reset(seed=1)
    env.step([0.0, 0.0, 0.5, 0.5])


def test_vector_env_arguments_and_reset_info():
    with pytest.raises(TypeError, match="whole number"):
        isolate.VectorEnv(num_envs=2.5)
    with pytest.raises(ValueError, match="1 to 256"):
        isolate.VectorEnv(num_envs=0)
    env = isolate.VectorEnv(num_envs=2, size=32)
    _, info = env.reset(seed=0)
    assert "workspace" in info and info["_workspace"].all(), info


def test_python_planners_cannot_hang_the_run():
    for push, error, match in [
        (((0.0, 0.0), (1e7, 1e7)), ValueError, "world origin"),
        (((0.0, 0.0), (0.0, 1.5)), ValueError, "off the table"),
        ({"start": (0.0, 0.0), "end": (0.1, 0.0), "speed_m_per_s": 1e-6}, ValueError, "speed_m_per_s"),
        ({"start": (0.0, 0.0), "end": (0.1, 0.0), "speed_m_per_s": 1e-30}, ValueError, "speed_m_per_s"),
        ({"start": (0.0, 0.0), "end": (0.1, 0.0), "reason": "x" * 100_000_000}, ValueError, "reason"),
        ({"start": (0.0, 0.0), "end": (0.1, 0.0), "speed": 0.05}, ValueError, "key"),
        (((0.0, float("nan")), (0.1, 0.0)), ValueError, "finite"),
    ]:
        t0 = time.monotonic()
        with pytest.raises(error, match=match):
            isolate.run("paper-01", lambda p, push=push: push)
        assert time.monotonic() - t0 < 5.0, push


def test_numpy_points_are_accepted():
    def planner(p):
        push = naive(p)
        if push is None:
            return None
        start, end = push[0], push[1]
        return np.array([start, end], dtype=np.float64)

    out = isolate.run("paper-01", planner)
    assert out["episodes"][0]["manipulations"] >= 1

    def as_dict(p):
        push = naive(p)
        return None if push is None else {"start": np.asarray(push[0]), "end": np.asarray(push[1], np.float32)}

    out = isolate.run("paper-01", as_dict)
    assert out["episodes"][0]["manipulations"] >= 1
    with pytest.raises(TypeError, match="pair of numbers"):
        isolate.run("paper-01", lambda p: {"start": (0.0, 0.0), "end": "left"})


def test_keyboard_interrupt_and_system_exit_inside_a_planner_propagate():
    def interrupt(p):
        raise KeyboardInterrupt

    def leave(p):
        raise SystemExit(3)

    class Oops(Exception):
        pass

    def oops(p):
        raise Oops("mine")

    with pytest.raises(KeyboardInterrupt):
        isolate.run("paper", interrupt)
    with pytest.raises(SystemExit):
        isolate.run("paper", leave)
    with pytest.raises(Oops, match="mine"):
        isolate.run("paper", oops)


def test_sigint_ends_a_run_within_a_second():
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            isolate.run("paper", ["lookahead", "paper", "naive"])
    finally:
        timer.cancel()
    assert time.monotonic() - t0 < 3.0


def test_scene_files_are_read_bounded_and_errors_name_them(tmp_path):
    env = isolate.Env(size=32)
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    for path, match in [("/dev/zero", "/dev/zero.*character device"), (str(fifo), "FIFO")]:
        t0 = time.monotonic()
        with pytest.raises(ValueError, match=match):
            env.reset(options={"scene": path})
        with pytest.raises(ValueError, match=match):
            isolate.Env(scene=path)
        assert time.monotonic() - t0 < 5.0
    with pytest.raises(FileNotFoundError, match="nowhere.json"):
        env.reset(options={"scene": str(tmp_path / "nowhere.json")})
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "isolate-scene/1"}')
    with pytest.raises(ValueError, match="bad.json"):
        env.reset(options={"scene": bad})
    big = '{"format": "isolate-scene/1", "pad": "' + "x" * (50 << 20) + '"}'
    with pytest.raises(ValueError, match="more than a scene file may hold"):
        env.reset(options={"scene": big})


def test_load_dataset_stays_inside_the_dataset_and_never_blocks(tmp_path, isolate_bin):
    out = tmp_path / "ds"
    subprocess.run(
        [isolate_bin, "dataset", "--scenes", "1", "--seed", "4", "--size", "32", "--planner", "paper", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    coco = json.loads((out / "annotations.json").read_text())
    first = coco["images"][0]
    os.remove(out / first["file_name"])
    os.mkfifo(out / first["file_name"])
    ds = isolate.load_dataset(out)
    with pytest.raises(ValueError, match="FIFO"):
        ds[0]
    coco["images"][1]["file_name"] = "../../../../etc/passwd"
    (out / "annotations.json").write_text(json.dumps(coco))
    ds = isolate.load_dataset(out)
    with pytest.raises(ValueError, match="inside the dataset"):
        ds[1]
    os.remove(out / "annotations.json")
    os.mkfifo(out / "annotations.json")
    with pytest.raises(ValueError, match="FIFO"):
        isolate.load_dataset(out)


def test_importing_prints_nothing_on_stderr():
    import sys

    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    code = "import isolate; isolate.Env(size=32).reset(seed=0)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "XDG_RUNTIME_DIR" not in out.stderr, out.stderr
