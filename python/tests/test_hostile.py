"""The Python entry points tried as a hostile user would: actions, planners, scenes, files,
signals. Every refusal is a Python exception of the expected type, quickly, with what is
wrong."""

import contextlib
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


@contextlib.contextmanager
def sigint_after(seconds):
    """A SIGINT to this process ``seconds`` into the block, with Python's own handler
    installed for it whatever the test runner was started with (a shell starting a command
    in the background without job control ignores SIGINT for it, and Python then installs
    no handler: os.kill(SIGINT) would do nothing)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, before)


def test_sigint_ends_a_run_within_a_second():
    t0 = time.monotonic()
    with sigint_after(1.0), pytest.raises(KeyboardInterrupt):
        isolate.run("paper", ["lookahead", "paper", "naive"])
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


def test_no_hostile_input_raises_a_panic():
    """Every input of this list is refused with an ordinary exception (or accepted): none
    raises pyo3's PanicException, which ``except Exception`` would miss."""
    cases = [
        lambda: isolate.Env(cap_per_noise=2**60).reset(seed=0),
        lambda: isolate.Env(cap_per_noise=2**70),
        lambda: isolate.Env(cap_per_noise=0),
        lambda: isolate.Env(size=2**40),
        lambda: isolate.Env(max_regions=2**63),
        lambda: isolate.Env(reward={"per_noise_removed": 1e308}),
        lambda: isolate.Env(reward={"per_noise_removed": float("inf")}),
        lambda: isolate.Env(reward={"interest_lost": "a lot"}),
        lambda: isolate.Env(reward={"unknown": 1.0}),
        lambda: isolate.Env(record=""),
        lambda: isolate.Env(scene="{"),
        lambda: isolate.Env(scene="paper-99"),
        lambda: isolate.Env(adapter="quantum"),
        lambda: isolate.VectorEnv(num_envs=0),
        lambda: isolate.VectorEnv(num_envs=2**40),
        lambda: isolate.random_scene(seed=2**64, count=5),
        lambda: isolate.random_scene(seed=1, count=2**40),
        lambda: isolate.run("paper-01", []),
        lambda: isolate.run("paper-01", [42]),
        lambda: isolate.run([], "paper"),
        lambda: isolate.load_dataset("/nonexistent"),
        lambda: isolate.load_dataset("/dev"),
    ]
    refused = 0
    for k, case in enumerate(cases):
        try:
            case()
        except Exception:
            refused += 1
        except BaseException as e:  # PanicException derives from BaseException
            pytest.fail(f"case {k} raised {type(e).__name__}: {e}")
    assert refused == len(cases), refused


def test_counts_and_weights_out_of_range_are_refused_naming_the_range():
    with pytest.raises(ValueError, match="cap_per_noise 1152921504606846976: 1 to 1000"):
        isolate.Env(cap_per_noise=2**60)
    with pytest.raises(ValueError, match="per_noise_removed = 1e308: a finite number"):
        isolate.Env(reward={"per_noise_removed": 1e308})
    with pytest.raises(ValueError, match="empty path"):
        isolate.Env(record="")


def test_planners_of_one_name_keep_rows_of_their_own():
    out = isolate.run("paper-01", ["naive", "naive", naive])
    names = [s["planner"] for s in out["summary"]]
    assert names == ["naive", "naive-2", "naive-3"], names
    assert all(s["episodes"] == 1 for s in out["summary"])


def test_two_threads_stepping_one_env_take_turns():
    env = isolate.Env(size=32, observation="vector")
    env.reset(seed=0)
    errors = []

    def work():
        try:
            for _ in range(3):
                env.step(env.action_space.sample())
        except Exception as e:  # a step after the episode ended is refused: fine
            if "ended" not in str(e) and "reset" not in str(e):
                errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in threads), "two threads on one Env deadlocked"
    assert not errors, errors


@pytest.mark.parametrize("busy", ["spin", "sleep"])
def test_ctrl_c_stops_a_planner_that_never_returns(busy):
    # "Never" is 30 s here, so that a broken build fails the test instead of hanging it.
    deadline = time.monotonic() + 30.0

    def planner(p):
        if busy == "spin":
            while time.monotonic() < deadline:
                pass
        else:
            time.sleep(30.0)

    t0 = time.monotonic()
    with sigint_after(1.0), pytest.raises(KeyboardInterrupt):
        isolate.run("paper-01", planner)
    assert time.monotonic() - t0 < 4.0, time.monotonic() - t0


def test_recordings_never_overwrite_earlier_ones(tmp_path):
    if not isolate._isolate.RERUN:
        pytest.skip("the extension was built without rerun recordings")
    folder = tmp_path / "rec"
    for run in range(2):
        # Two environments as two processes would make them: numbering restarts in each.
        env = isolate.PushIsolateEnv(observation="vector", record=str(folder), scene="paper-01", cap_per_noise=1)
        env.reset(seed=run)
        env.step(env.action_space.sample())
        env.reset(seed=run + 10)
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["env0-episode00001.rrd", "env0-episode00002.rrd"], names


def test_load_dataset_names_the_file_and_what_a_coco_file_lacks(tmp_path):
    path = tmp_path / "annotations.json"
    for coco, says in [
        ({"images": [], "annotations": []}, "no 'categories' list"),
        ({"categories": [], "annotations": []}, "no 'images' list"),
        ({"images": [], "categories": [], "annotations": [{"id": 1}]}, 'annotations\\[0\\] has no "image_id"'),
        ([1, 2], "not a JSON object"),
    ]:
        path.write_text(json.dumps(coco))
        with pytest.raises(ValueError, match=says) as e:
            isolate.load_dataset(tmp_path)
        assert str(path) in str(e.value)
    path.write_text("{")
    with pytest.raises(ValueError, match="not JSON"):
        isolate.load_dataset(tmp_path)


def test_a_coco_file_too_large_for_the_memory_left_is_a_memory_error(tmp_path):
    """The 7 GiB case on a small scale: memory capped (RLIMIT_AS) to what a 200 MB file
    takes once, not twice. Reading it into a Python bytes object fails as a MemoryError
    naming the file, not as a panic."""
    import sys

    with open(tmp_path / "annotations.json", "wb") as f:
        f.truncate(200 << 20)
    code = f"""
import resource, isolate
size_kb = int(next(l for l in open('/proc/self/status') if l.startswith('VmSize')).split()[1])
limit = size_kb * 1024 + (300 << 20)
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
try:
    isolate.load_dataset({str(tmp_path)!r})
except MemoryError as e:
    print("MemoryError:", e)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "MemoryError:" in out.stdout and "annotations.json" in out.stdout, (out.stdout, out.stderr)
