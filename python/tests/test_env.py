import json
import os
import subprocess

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import isolate
from naive import naive


def test_the_registered_env_passes_gymnasiums_checker():
    env = gymnasium.make("isolate/PushIsolate-v0", render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env = isolate.PushIsolateEnv(eval_views=True)
    check_env(env)
    obs, _ = env.reset(seed=3)
    assert {"eval_3_colour", "eval_3_ids", "eval_3_depth"} <= obs.keys()


def test_the_quick_start_line_works():
    env = gymnasium.make("isolate/PushIsolate-v0")
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and np.isfinite(reward)
    assert {"kind", "noise_removed", "metrics"} <= info.keys()


def run_actions(seed, n=6):
    env = isolate.PushIsolateEnv(render_mode="rgb_array")
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    rewards = []
    for _ in range(n):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        trace.append(obs)
        rewards.append((r, term, trunc, json.dumps(info, sort_keys=True)))
        if term or trunc:
            break
    return trace, rewards, env.render()


def test_the_same_seed_gives_the_same_observations_and_rewards_byte_for_byte():
    a_obs, a_rewards, a_frame = run_actions(11)
    b_obs, b_rewards, b_frame = run_actions(11)
    assert a_rewards == b_rewards
    for a, b in zip(a_obs, b_obs):
        assert a.keys() == b.keys()
        for k in a:
            assert np.asarray(a[k]).tobytes() == np.asarray(b[k]).tobytes(), k
    assert a_frame.tobytes() == b_frame.tobytes()
    c_obs, _, _ = run_actions(12)
    assert c_obs[0]["top_colour"].tobytes() != a_obs[0]["top_colour"].tobytes()


def test_a_push_through_noise_is_rewarded_and_the_reward_adds_up():
    env = isolate.PushIsolateEnv()
    env.reset(options={"scene": "paper-01"})
    p = env.perception()
    start, end, _ = naive(p)
    ws = env.workspace()
    to_action = lambda q: [
        2 * (q[0] - ws["x_m"][0]) / (ws["x_m"][1] - ws["x_m"][0]) - 1,
        2 * (q[1] - ws["y_m"][0]) / (ws["y_m"][1] - ws["y_m"][0]) - 1,
    ]
    total = 0.0
    for _ in range(3):
        p = env.perception()
        start, end, _ = naive(p)
        _, r, term, trunc, info = env.step(np.array(to_action(start) + to_action(end), np.float32))
        expected = (
            info["noise_removed"]
            - 0.5 * info["interest_moved"]
            - 5.0 * info["interest_lost"]
            - 0.01 * info["robot_time_s"]
        )
        assert r == pytest.approx(expected, abs=1e-6)
        total += info["noise_removed"]
    assert total >= 1, "three naive pushes on paper-01 push some noise out"


def test_a_python_naive_planner_gives_exactly_the_built_in_naive_metrics():
    ours = isolate.run("paper", naive)
    theirs = isolate.run("paper", "naive")
    assert len(ours["episodes"]) == len(theirs["episodes"]) == 10
    for a, b in zip(ours["episodes"], theirs["episodes"]):
        assert a["scene"] == b["scene"]
        assert a["planner"] == "naive" and b["planner"] == "naive"
        for k in b:
            if k in ("wall_time_s", "pushes"):
                continue
            assert a[k] == b[k], (a["scene"], k)
        assert [(p["start_m"], p["end_m"], p["target_m"]) for p in a["pushes"]] == [
            (p["start_m"], p["end_m"], p["target_m"]) for p in b["pushes"]
        ]


def test_a_planner_class_is_made_per_episode_and_its_errors_are_reported():
    class Once:
        def __init__(self):
            self.done = False

        def __call__(self, perception):
            if self.done or perception.is_clear():
                return None
            self.done = True
            return naive(perception)

    out = isolate.run(["paper-01", "paper-02"], Once)
    assert [e["manipulations"] for e in out["episodes"]] == [1, 1]
    assert out["episodes"][0]["planner"] == "Once"

    with pytest.raises(TypeError, match="pair of numbers"):
        isolate.run("paper-01", lambda p: ("left", "right"))
    with pytest.raises(ValueError, match="built-in planners"):
        isolate.run("paper-01", "greedy")


def test_observations_equal_the_pngs_isolate_render_writes(tmp_path, isolate_bin, root):
    scene = root / "assets" / "scenes" / "paper-04.json"
    subprocess.run([isolate_bin, "render", "--scene", str(scene), "--out", str(tmp_path / "r")], check=True, capture_output=True)
    env = isolate.PushIsolateEnv(eval_views=True)
    obs, _ = env.reset(options={"scene": scene.read_text()})
    for cam, name in (("top", "top"), ("eval_1", "eval-1"), ("eval_2", "eval-2"), ("eval_3", "eval-3")):
        colour = isolate.read_png(str(tmp_path / "r" / f"{name}.png"))
        assert np.array_equal(obs[f"{cam}_colour"], colour[:, :, :3]), cam
        ids = isolate.read_png(str(tmp_path / "r" / f"{name}-ids.png"))
        assert np.array_equal(obs[f"{cam}_ids"], ids.astype(np.uint32)), cam
        depth_mm = isolate.read_png(str(tmp_path / "r" / f"{name}-depth.png")).astype(np.int64)
        ours_mm = np.rint(obs[f"{cam}_depth"].astype(np.float64) * 1000.0).astype(np.int64)
        assert np.abs(ours_mm - depth_mm).max() <= 1, cam
        assert np.array_equal(depth_mm == 0, obs[f"{cam}_depth"] == 0), cam


def test_the_vector_env_agrees_with_single_envs_on_the_same_seeds():
    n, steps = 2, 4
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    venv = isolate.VectorEnv(num_envs=n)
    vobs, _ = venv.reset(seed=20)
    vtrace = [vobs]
    vrewards = []
    for t in range(steps):
        o, r, term, trunc, _ = venv.step(actions[t])
        vtrace.append(o)
        vrewards.append(r)
        assert not (term.any() or trunc.any()), "four pushes do not end these episodes"
    for i in range(n):
        env = isolate.PushIsolateEnv()
        obs, _ = env.reset(seed=20 + i)
        assert obs["top_colour"].tobytes() == vtrace[0]["top_colour"][i].tobytes()
        for t in range(steps):
            obs, r, _, _, _ = env.step(actions[t, i])
            assert r == vrewards[t][i]
            for k in obs:
                assert np.asarray(obs[k]).tobytes() == np.asarray(vtrace[t + 1][k][i]).tobytes(), (i, t, k)


def test_bad_arguments_are_refused_with_what_is_wrong():
    # Each message names the keyword the user gave.
    with pytest.raises(ValueError, match="size 8"):
        isolate.PushIsolateEnv(size=8)
    with pytest.raises(ValueError, match="adapter"):
        isolate.PushIsolateEnv(adapter="quantum")
    with pytest.raises(ValueError, match="max_regions 0"):
        isolate.VectorEnv(num_envs=2, max_regions=0)
    with pytest.raises(TypeError, match="colour"):
        isolate.PushIsolateEnv(colour="green")
    with pytest.raises(TypeError):
        isolate.PushIsolateEnv(size=64.5)
    with pytest.raises(ValueError, match="reward weight"):
        isolate.PushIsolateEnv(reward={"bonus": 1.0})
    with pytest.raises(ValueError, match="scene from Python"):
        isolate.PushIsolateEnv(scene='{"format": "isolate-scene/1"')
    env = isolate.PushIsolateEnv()
    with pytest.raises(ValueError, match="scene from Python"):
        env.reset(options={"scene": '{"format": "isolate-scene/1"'})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="4 numbers"):
        env.step([0.0, 0.0])


def test_both_environments_keep_one_settings_object():
    env = isolate.PushIsolateEnv(size=32, cap_per_noise=2, lost_policy="keep", reward={"interest_lost": -9.0})
    venv = isolate.VectorEnv(num_envs=2, size=32, cap_per_noise=2, lost_policy="keep")
    for s in (env.settings, venv.settings):
        assert isinstance(s, isolate.EnvSettings)
        assert (s.size, s.cap_per_noise, s.lost_policy, s.eval_views, s.max_regions) == (32, 2, "keep", False, 32)
    assert env.settings.reward["interest_lost"] == -9.0
    assert env.settings.reward["per_noise_removed"] == 1.0
    assert env.observation_space["top_colour"].shape == (32, 32, 3)
    assert venv.single_observation_space["top_colour"].shape == (32, 32, 3)


def test_load_dataset_gives_arrays_that_match_the_annotations(tmp_path, isolate_bin):
    out = tmp_path / "ds"
    subprocess.run(
        [isolate_bin, "dataset", "--scenes", "3", "--seed", "4", "--split", "0.5,0.5,0", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    with pytest.raises(FileNotFoundError, match="split"):
        isolate.load_dataset(out)
    total = 0
    for split in ("train", "val"):
        ds = isolate.load_dataset(out, split)
        total += len(ds)
        item = ds[0]
        assert item["colour"].shape == (128, 128, 3) and item["colour"].dtype == np.uint8
        assert item["ids"].dtype == np.uint16 and item["depth_m"].dtype == np.float32
        for a in item["annotations"]:
            assert a["image_id"] == item["image"]["id"]
        interest = [a for a in item["annotations"] if a["category_id"] == 1]
        if interest:
            ids = item["ids"]
            # The object of interest is brick 0 (ID 2): its pixel count is the annotation's area.
            assert int((ids == 2).sum()) == interest[0]["area"]
    assert total > 0


def test_the_vector_env_autoresets_the_world_after_its_episode_ends():
    venv = isolate.VectorEnv(num_envs=2, scene="paper-05", cap_per_noise=1)
    venv.reset(seed=1)
    venv.action_space.seed(2)
    done_before = np.zeros(2, bool)
    ended = 0
    for _ in range(40):
        obs, r, term, trunc, info = venv.step(venv.action_space.sample())
        # The step after an end resets that world: no push, no reward.
        assert (r[done_before] == 0).all()
        assert not (term[done_before] | trunc[done_before]).any()
        ended += int((term | trunc).sum())
        done_before = term | trunc
        assert venv.observation_space.contains(obs)
    assert ended >= 1, "with one push per noise brick, some episode ends in 40 steps"


def test_make_vec_builds_the_vector_env_from_the_registration():
    venv = gymnasium.make_vec("isolate/PushIsolate-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(venv, isolate.VectorEnv) and venv.num_envs == 2
    obs, _ = venv.reset(seed=0)
    assert obs["top_colour"].shape == (2, 128, 128, 3)
    _, r, _, _, info = venv.step(venv.action_space.sample())
    assert r.shape == (2,) and info["noise_removed"].shape == (2,)


def test_a_suite_folder_scores_a_policy_beside_the_built_in_planners(tmp_path, isolate_bin):
    suite = tmp_path / "suite"
    subprocess.run(
        [isolate_bin, "scenes", "suite", "--tier", "moderate", "--seed", "5", "--count", "2",
         "--out", str(suite)],
        check=True,
        capture_output=True,
    )
    # A policy that never pushes: it gives up at once, isolating nothing.
    out = isolate.bench_planners(suite, [lambda p: None, "naive"])
    groups = {(g["group"], g["planner"]): g for g in out["groups"]}
    assert {e["scene"] for e in out["episodes"]} == {"moderate-dense-5", "moderate-shell-border-6"}
    names = {g["planner"] for g in out["groups"]}
    assert "naive" in names and len(names) == 2, names
    policy = next(n for n in names if n != "naive")
    idle = groups[("all", policy)]
    assert idle["episodes"] == 2 and idle["isolated"] == 0 and idle["gave_up"] == 2
    assert 0.0 <= idle["isolated_ci_pct"][0] <= idle["isolated_ci_pct"][1] <= 100.0
    assert ("moderate/dense", "naive") in groups and ("moderate/all", "naive") in groups
    # The same folder through run(): the same episodes, the same rules.
    run = isolate.run(suite, "naive")
    assert sorted(e["scene"] for e in run["episodes"]) == sorted(
        e["scene"] for e in out["episodes"] if e["planner"] == "naive"
    )


def test_a_vector_observation_is_the_pixel_one_in_action_coordinates():
    import gymnasium

    pix = isolate.PushIsolateEnv(size=64, scene="paper-02")
    vec = isolate.PushIsolateEnv(size=64, scene="paper-02", observation="vector")
    gymnasium.utils.env_checker.check_env(
        isolate.PushIsolateEnv(size=64, observation="vector"), skip_render_check=True
    )
    assert set(vec.observation_space.spaces) == {"regions", "region_count", "robot_joints"}
    (po, pinfo), (vo, vinfo) = pix.reset(seed=3), vec.reset(seed=3)
    rng = np.random.default_rng(5)
    for step in range(4):
        ws = pinfo["workspace"] if step == 0 else pix.workspace()
        assert po["region_count"] == vo["region_count"]
        n = int(po["region_count"])
        assert n > 0
        for r_pix, r_vec in zip(po["regions"][:n], vo["regions"][:n]):
            ax, ay = pix.world_to_action(float(r_pix[1]), float(r_pix[2]))
            assert abs(r_vec[1] - max(-4, min(4, ax))) < 1e-5
            assert abs(r_vec[2] - max(-4, min(4, ay))) < 1e-5
            x, y = vec.action_to_world(float(r_vec[1]), float(r_vec[2]))
            if abs(ax) < 4 and abs(ay) < 4:
                assert abs(x - r_pix[1]) < 1e-5 and abs(y - r_pix[2]) < 1e-5
            assert abs(r_vec[3] - r_pix[3] / 64**2) < 1e-7
            assert r_vec[0] == r_pix[0] and r_vec[4] == r_pix[4] and r_vec[5] == r_pix[5]
        assert vec.observation_space.contains(vo)
        a = rng.uniform(-1, 1, 4).astype(np.float32)
        po, pr, pt, ptr, _ = pix.step(a)
        vo, vr, vt, vtr, _ = vec.step(a)
        assert (pr, pt, ptr) == (vr, vt, vtr)
        assert ws == vec.workspace()
        if pt or ptr:
            break
    assert vec.render() is None
    shown = isolate.PushIsolateEnv(size=64, observation="vector", render_mode="rgb_array")
    shown.reset(seed=1)
    assert shown.render().shape == (128, 128, 3)
    with pytest.raises(ValueError, match="observation"):
        isolate.PushIsolateEnv(observation="pictures")
    with pytest.raises(ValueError, match="eval_views"):
        isolate.PushIsolateEnv(observation="vector", eval_views=True)
    venv = isolate.VectorEnv(num_envs=2, size=64, observation="vector")
    obs, _ = venv.reset(seed=0)
    assert set(obs) == {"regions", "region_count", "robot_joints"}
    assert venv.single_observation_space.contains({k: v[0] for k, v in obs.items()})


def test_record_writes_a_rerun_recording_per_episode(tmp_path):
    folder = tmp_path / "recordings"
    if not isolate._isolate.RERUN:
        # A build without the feature says so, naming it.
        with pytest.raises(RuntimeError, match="--features rerun"):
            isolate.PushIsolateEnv(record=str(folder))
        assert os.environ.get("ISOLATE_RERUN") != "require", "ISOLATE_RERUN=require: build with --features rerun"
        pytest.skip("the extension was built without rerun recordings")
    env = isolate.PushIsolateEnv(observation="vector", record=str(folder), scene="paper-01", cap_per_noise=1)
    assert env.settings.record == str(folder)
    obs, _ = env.reset(seed=0)
    assert not any(k.endswith("_colour") for k in obs), "recording renders views, the observation still holds none"
    env.action_space.seed(0)
    over = False
    while not over:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        over = terminated or truncated
    first = folder / "env0-episode00001.rrd"
    assert first.read_bytes()[:4] == b"RRF2"
    # A reset that cuts an episode short records it as far as it went.
    env.reset(seed=1)
    env.step(env.action_space.sample())
    env.reset(seed=2)
    assert (folder / "env0-episode00002.rrd").read_bytes()[:4] == b"RRF2"
    assert sorted(p.name for p in folder.iterdir()) == ["env0-episode00001.rrd", "env0-episode00002.rrd"]
    with pytest.raises(ValueError, match="not a folder"):
        isolate.PushIsolateEnv(record=str(first))
