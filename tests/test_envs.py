import json
import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import roomenv  # noqa: F401
from roomenv.errors import ConfigError
from roomenv.rooms import DataSourceError
from roomenv.wrappers import SB3Observation, object_names

pytestmark = pytest.mark.slow
SMALL = dict(split="test", resolution=64)
JSONL_ROW = {"id": "r0", "room": "kitchen", "objects": ["stove", "refrigerator", "sink"]}


@pytest.fixture
def jsonl(tmp_path):
    path = tmp_path / "rooms.jsonl"
    path.write_text(json.dumps(JSONL_ROW) + "\n" + json.dumps({"room": "bedroom", "objects": ["bed"]}) + "\n")
    return path


@pytest.mark.parametrize("env_id,kwargs", [
    ("RoomClassify-v0", dict(views_per_room=2, **SMALL)),
    ("RoomClassify-v0", dict(views_per_room=2, obs_keys=("rgb", "depth", "semantic", "objects"), **SMALL)),
    ("RoomClassify-v0", dict(views_per_room=2, obs_keys=("visible_objects", "visible_distance", "visible_in_room"),
                             **SMALL)),
    ("RoomClassifyActive-v0", dict(obs_keys=("seen_objects", "seen_distance", "steps"), **SMALL)),
    ("RoomClassifyActive-v0", dict(obs_keys=("visible_in_room", "seen_in_room", "steps"), **SMALL)),
    ("RoomClassifyActive-v0", dict(obs_keys=("gps", "compass", "steps"), **SMALL)),
    ("RoomClassifyActive-v0", dict(**SMALL)),
    ("RoomClassifyActive-v0", dict(look_actions=True, **SMALL)),
])
def test_check_env_passes(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    check_env(env.unwrapped, skip_render_check=False)
    env.close()
    env.close()


def test_every_registered_id_passes_check_env():
    ids = [i for i in gym.registry if i.startswith("RoomClassify")]
    assert sorted(ids) == ["RoomClassify-v0", "RoomClassifyActive-v0"]
    for env_id in ids:
        env = gym.make(env_id, **SMALL)
        check_env(env.unwrapped)
        env.close()


def test_default_env_after_install():
    env = gym.make("RoomClassify-v0")
    obs, info = env.reset(seed=0)
    assert sorted(obs) == ["object_labels", "object_mask", "object_positions", "objects", "rgb", "room_size"]
    assert obs["rgb"].shape == (224, 224, 3) and obs["rgb"].dtype == np.uint8
    assert info["label"] in env.unwrapped.room_labels
    env.close()


def test_sb3_check_env_on_wrapper():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for env_id in ("RoomClassify-v0", "RoomClassifyActive-v0"):
        env = SB3Observation(gym.make(env_id, **SMALL).unwrapped)
        sb3_check_env(env, warn=True)
        env.close()


def test_sb3_observation_bounds_keep_padding_apart_from_label_zero_and_clip_what_is_far():
    env = SB3Observation(gym.make("RoomClassify-v0", obs_keys=("depth", "objects", "object_labels", "object_positions",
                                                                "object_mask", "room_size"), **SMALL).unwrapped,
                         max_depth=0.9, max_extent=2.0)
    space = env.observation_space
    n_labels = len(env.unwrapped.object_vocabulary)
    assert float(space["object_labels"].low.min()) == -1.0                 # padding stays -1, apart from label 0
    assert float(space["object_labels"].high.max()) == n_labels - 1
    assert space["depth"].shape == (*env.unwrapped.observation_space["depth"].shape, 1)
    assert float(space["depth"].high.max()) == pytest.approx(0.9) and float(space["object_positions"].high.max()) == 2.0
    assert "semantic" not in space.spaces
    obs, _ = env.reset(seed=0)
    raw = env.unwrapped._copy_obs()
    labels = np.asarray(raw["object_labels"])
    assert (labels == -1).any() and (obs["object_labels"] == labels).all()   # unchanged, -1 kept
    assert float(obs["depth"].max()) <= np.float32(0.9) and float(np.asarray(raw["depth"]).max()) > 0.9   # far depth clipped
    np.testing.assert_allclose(obs["object_positions"], np.clip(np.asarray(raw["object_positions"]).ravel(), -2, 2))
    assert all(space[k].contains(obs[k]) for k in space.spaces)
    env.close()


def test_episode_rewards_tally_image_accuracy():
    env = gym.make("RoomClassify-v0", views_per_room=3, **SMALL)
    obs, info = env.reset(seed=1)
    assert info["n_views"] == 3
    total, steps = 0.0, 0
    answers = [info["label_index"], 0, info["label_index"]]
    for answer in answers:
        obs, reward, terminated, truncated, step_info = env.step(answer)
        total += reward
        steps += 1
        assert step_info["correct"] == (answer == info["label_index"])
    assert terminated and not truncated and steps == 3
    assert total == sum(a == info["label_index"] for a in answers)
    names = object_names(obs, env)
    assert names == sorted(set(env.unwrapped.record.object_labels["nyuClass"]))
    env.close()


def test_observations_describe_the_room():
    env = gym.make("RoomClassify-v0", views_per_room=1, **SMALL)
    obs, info = env.reset(seed=0, options={"episode_index": 3})
    record = env.unwrapped.record
    mask = obs["object_mask"].astype(bool)
    labels = [env.unwrapped.object_vocabulary[i] for i in obs["object_labels"][mask]]
    assert labels == record.object_labels["nyuClass"][: env.unwrapped.max_objects]
    np.testing.assert_allclose(obs["room_size"], record.room_size)
    assert np.all(np.abs(obs["object_positions"][mask]) <= record.room_size / 2 + 0.05)
    assert (obs["object_labels"][~mask] == -1).all()
    env.close()


def test_same_seed_same_episodes_and_images_within_process():
    runs = []
    for _ in range(2):
        env = gym.make("RoomClassify-v0", views_per_room=2, shuffle=True, **SMALL)
        obs, info = env.reset(seed=5)
        obs2, *_ = env.step(0)
        runs.append((info["scene_id"], info["room_id"], info["pose"], obs["rgb"], obs2["rgb"]))
        env.close()
    assert runs[0][:3] == runs[1][:3]
    np.testing.assert_array_equal(runs[0][3], runs[1][3])
    np.testing.assert_array_equal(runs[0][4], runs[1][4])


DETERMINISM_SCRIPT = """
import hashlib, gymnasium as gym, roomenv
env = gym.make("RoomClassifyActive-v0", split="test", resolution=64)
obs, info = env.reset(seed=11)
digest = hashlib.sha256(obs["rgb"].tobytes())
for action in [0, 1, 0, 2, 0]:
    obs, *_ = env.step(action)
    digest.update(obs["rgb"].tobytes())
print(info["scene_id"], info["room_id"], digest.hexdigest())
"""


def test_determinism_across_processes():
    outputs = [subprocess.run([sys.executable, "-c", DETERMINISM_SCRIPT], capture_output=True, text=True,
                              check=True).stdout.split()[-3:] for _ in range(2)]
    assert outputs[0] == outputs[1]


def test_reset_options_pick_a_room():
    env = gym.make("RoomClassify-v0", views_per_room=1, **SMALL)
    record = env.unwrapped.records[4]
    _, info = env.reset(options={"scene_id": record.scene_id, "room_id": record.room_id})
    assert (info["scene_id"], info["room_id"]) == (record.scene_id, record.room_id)
    with pytest.raises(ValueError, match="no room scene_id='nope'"):
        env.reset(options={"scene_id": "nope", "room_id": 0})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"room": 3})
    # before: a scene_id alone said there was no such room, and episode_index silently won over scene_id + room_id
    with pytest.raises(ValueError, match="reset option scene_id needs room_id too: a room is named by scene_id"):
        env.reset(options={"scene_id": record.scene_id})
    with pytest.raises(ValueError, match="reset options name the episode twice .* give episode_index or scene_id"):
        env.reset(options={"episode_index": 0, "scene_id": record.scene_id, "room_id": record.room_id})
    env.close()


def test_episodes_iterate_the_split_in_order():
    env = gym.make("RoomClassify-v0", views_per_room=1, obs_keys=("objects",), **SMALL)
    seen = [env.reset(seed=0)[1]["episode_index"]] + [env.reset()[1]["episode_index"] for _ in range(4)]
    assert seen == [0, 1, 2, 3, 4]
    env.close()


def test_invalid_actions_and_options():
    env = gym.make("RoomClassify-v0", views_per_room=1, **SMALL)
    env.reset(seed=0)
    for bad in (23, -1, 2.5, "kitchen"):
        with pytest.raises(ValueError, match="invalid action"):
            env.step(bad)
    env.close()
    with pytest.raises(ValueError, match="unknown label space 'nyu40'"):
        gym.make("RoomClassify-v0", label_space="nyu40", **SMALL)
    with pytest.raises(ValueError, match="unknown split 'training'"):
        gym.make("RoomClassify-v0", split="training")
    with pytest.raises(ValueError, match="views_per_room"):
        gym.make("RoomClassify-v0", views_per_room=0, **SMALL)
    with pytest.raises(ValueError, match="resolution"):
        gym.make("RoomClassify-v0", split="test", resolution=(64,))
    with pytest.raises(ValueError, match="unknown observation keys \\['lidar'\\]"):
        gym.make("RoomClassify-v0", obs_keys=("lidar",), **SMALL)
    with pytest.raises(DataSourceError, match="unknown data source 'habitat'"):
        gym.make("RoomClassify-v0", source="habitat")


def test_missing_dataset_paths(tmp_path):
    with pytest.raises(FileNotFoundError, match="dataset directory not found: .*nowhere"):
        gym.make("RoomClassify-v0", source="mp3d", data_path=str(tmp_path / "nowhere"))
    with pytest.raises(DataSourceError, match="room-object file not found: .*none.jsonl"):
        gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(tmp_path / "none.jsonl"))
    with pytest.raises(DataSourceError, match="needs data_path"):
        gym.make("RoomClassify-v0", source="mp3d")


def test_language_only_source(jsonl):
    env = gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(jsonl))
    check_env(env.unwrapped)
    obs, info = env.reset(seed=0)
    assert sorted(obs) == ["object_labels", "object_mask", "objects"]
    assert object_names(obs, env) == ["refrigerator", "sink", "stove"]
    obs, reward, terminated, truncated, info = env.step(env.unwrapped.room_labels.index("kitchen"))
    assert reward == 1.0 and terminated
    with pytest.raises(ValueError, match="no \\['rgb'\\] observations"):
        gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(jsonl), obs_keys=("rgb",))
    env.close()


@pytest.mark.parametrize("line,message", [
    ('{"room": "kitchenette", "objects": []}', "field 'room' has unknown room label 'kitchenette'"),
    ('{"room": "kitchen", "objects": ["warp core"]}', "labels outside nyuClass: \\['warp core'\\]"),
    ('{"room": "kitchen"', "not valid JSON"),
    ('{"room": "kitchen", "objects": "sink"}', "'objects' must be a list"),
])
def test_malformed_room_object_files(tmp_path, line, message):
    path = tmp_path / "bad.jsonl"
    path.write_text(json.dumps(JSONL_ROW) + "\n" + line + "\n")
    with pytest.raises(DataSourceError, match=f"bad.jsonl:2: .*{message}"):
        gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(path))


def test_mp3d_directory_source(small_dataset):
    env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(small_dataset), split="all",
                   resolution=64, views_per_room=2)
    obs, info = env.reset(seed=0)
    from roomenv.scene.mp3d import load_scene

    first = load_scene(small_dataset / "procedural_000003")
    room = first.labelled_rooms()[0]
    assert (info["scene_id"], info["room_id"], info["label"]) == ("procedural_000003", room.id, room.label)
    names = [env.unwrapped.object_vocabulary[i] for i in np.flatnonzero(obs["objects"])]
    assert names == first.room_object_labels(room.id, "nyuClass")
    assert obs["rgb"].std() > 5
    env.close()


def _step_vec(envs):
    obs, infos = envs.reset(seed=3)
    assert obs["rgb"].shape == (2, 64, 64, 3)
    for _ in range(5):
        obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
        assert rewards.shape == (2,)
    envs.close()


def test_make_vec_sync():
    _step_vec(gym.make_vec("RoomClassify-v0", num_envs=2, vectorization_mode="sync", views_per_room=2,
                           shuffle=True, **SMALL))


def test_make_vec_async_in_a_process_that_has_rendered():
    """Mesa's EGL state does not survive fork(): such a parent uses the 'spawn' start method."""
    _step_vec(gym.make_vec("RoomClassify-v0", num_envs=2, vectorization_mode="async",
                           vector_kwargs={"context": "spawn"}, views_per_room=2, shuffle=True, **SMALL))


ASYNC_SCRIPT = """
import gymnasium as gym, roomenv
envs = gym.make_vec("RoomClassify-v0", num_envs=2, vectorization_mode="async", split="test",
                    resolution=64, views_per_room=2, shuffle=True)
obs, infos = envs.reset(seed=3)
for _ in range(5):
    obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
print(obs["rgb"].shape, rewards.shape, sorted(set(infos["scene_id"])))
envs.close()
"""


def test_make_vec_async_default_fork():
    run = subprocess.run([sys.executable, "-c", ASYNC_SCRIPT], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "(2, 64, 64, 3) (2,)" in run.stdout


def test_active_env_moves_and_answers():
    env = gym.make("RoomClassifyActive-v0", step_cost=0.05, max_steps=4, **SMALL)
    obs, info = env.reset(seed=2)
    start = info["pose"]
    obs, reward, terminated, truncated, info = env.step(1)   # turn left 30 degrees
    assert reward == pytest.approx(-0.05) and not terminated
    assert info["pose"][3] == pytest.approx((start[3] + np.radians(30)) % (2 * np.pi))
    moved = env.step(0)[4]
    if not moved["collided"]:
        dx = np.hypot(moved["pose"][0] - start[0], moved["pose"][1] - start[1])
        assert dx == pytest.approx(0.25)
        assert env.unwrapped._free.is_free(*moved["pose"][:2])
    answer = 3 + info["label_index"]
    obs, reward, terminated, truncated, info = env.step(answer)
    assert terminated and info["correct"] and reward == pytest.approx(1 - 0.05)
    env.reset(seed=2)
    for step in range(4):
        *_, terminated, truncated, _ = env.step(1)
    assert truncated and not terminated
    env.close()


def test_active_env_never_walks_into_occupied_space():
    env = gym.make("RoomClassifyActive-v0", max_steps=60, obs_keys=("steps",), **SMALL)
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(60):
        *_, info = env.step(int(rng.choice([0, 0, 0, 1, 2])))
        assert env.unwrapped._free.is_free(*info["pose"][:2])
    env.close()


def test_render_rgb_array_shows_view_and_map():
    env = gym.make("RoomClassify-v0", views_per_room=2, render_mode="rgb_array", **SMALL)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (64, 128, 3) and frame.dtype == np.uint8
    assert frame[:, 64:].std() > 10     # the map has free and occupied cells
    env.close()


def _place(env, want_free_ahead: bool, step=0.25):
    """Put the agent on a free cell facing +x whose cell ``step`` ahead is free (or not)."""
    from roomenv.sim.freespace import Pose

    base = env.unwrapped
    grid = base._free
    for row, col in zip(*np.nonzero(grid.free)):
        x, y = grid.cell_center(row, col)
        if grid.is_free(x + step, y) == want_free_ahead:
            base.pose = Pose(float(x), float(y), base.pose.z, 0.0)
            return base.pose
    pytest.skip("no such cell in this room")


def test_active_env_forward_turn_and_look_exactly():
    env = gym.make("RoomClassifyActive-v0", look_actions=True, max_steps=30, obs_keys=("steps",), **SMALL)
    env.reset(seed=0)
    start = _place(env, want_free_ahead=True)
    *_, info = env.step(0)
    assert not info["collided"]
    assert info["pose"][:2] == pytest.approx((start.x + 0.25, start.y))     # 0.25 m along the heading, +x
    blocked = _place(env, want_free_ahead=False)
    *_, info = env.step(0)
    assert info["collided"] and info["pose"] == (blocked.x, blocked.y, blocked.z, blocked.yaw)
    *_, info = env.step(2)                                                    # turn right: clockwise
    assert info["pose"][3] == pytest.approx(2 * np.pi - np.radians(30))
    pitches = [env.step(3)[4]["pitch"] for _ in range(4)]                   # look up, capped at 45
    assert pitches == pytest.approx(np.radians([15, 30, 45, 45]))
    pitches = [env.step(4)[4]["pitch"] for _ in range(7)]
    assert pitches[-1] == pytest.approx(-np.radians(45)) and pitches[-2] == pytest.approx(-np.radians(45))
    env.close()


def test_active_env_odometry_is_habitat_s_gps_and_compass():
    """gps: where the agent is relative to its start, in the start's frame (forward, left), metres;
    compass: its heading relative to the start's, counter-clockwise, in [-pi, pi)."""
    env = gym.make("RoomClassifyActive-v0", max_steps=40, obs_keys=("gps", "compass"), **SMALL)
    for seed in range(30):   # a start from which, turned left by 90 degrees, a step forward is free
        obs, info = env.reset(seed=seed)
        assert obs["gps"].tolist() == [0.0, 0.0] and obs["compass"].tolist() == [0.0]
        for _ in range(3):
            obs, *_ = env.step(1)
        assert obs["compass"][0] == pytest.approx(np.pi / 2, abs=1e-6) and obs["gps"].tolist() == [0.0, 0.0]
        obs, _, _, _, step = env.step(0)
        if not step["collided"]:
            break
    else:
        pytest.skip("no start with a free step to its left")
    assert obs["gps"] == pytest.approx([0.0, 0.25], abs=1e-6)        # a quarter metre to the start's left
    x0, y0, _, yaw0 = info["pose"]
    for action in [1] * 4 + [0] * 2 + [2] * 9:                        # on round past +-180 degrees
        obs, _, _, _, step = env.step(action)
        x, y, _, yaw = step["pose"]
        dx, dy = x - x0, y - y0
        assert obs["gps"] == pytest.approx([np.cos(yaw0) * dx + np.sin(yaw0) * dy,
                                            -np.sin(yaw0) * dx + np.cos(yaw0) * dy], abs=1e-5)
        heading = obs["compass"][0]
        assert -np.pi <= heading < np.pi
        assert np.cos(heading) == pytest.approx(np.cos(yaw - yaw0), abs=1e-5)
        assert np.sin(heading) == pytest.approx(np.sin(yaw - yaw0), abs=1e-5)
    assert obs["compass"][0] == pytest.approx(np.radians(90 + 120 - 270), abs=1e-5)   # -60 degrees
    env.reset(seed=0)
    assert env.unwrapped.odometry()[0].tolist() == [0.0, 0.0]         # a new episode starts over
    env.close()


def test_top_down_map_is_the_depth_seen_so_far_placed_by_odometry():
    """TopDownMap built from depth, gps and compass equals the same depth placed by the true poses
    (info's, world frame, moved into the start frame), step after step over a turn and a walk;
    it starts over at reset, and it needs depth and odometry."""
    from roomenv.sim.camera import Camera
    from roomenv.wrappers import TopDownMap

    env = TopDownMap(gym.make("RoomClassifyActive-v0", max_steps=40, obs_keys=("depth", "gps", "compass"), **SMALL),
                     size_m=10.0, cell_m=0.1)
    check_env(env)
    obs, info = env.reset(seed=3)
    x0, y0, z0, yaw0 = info["pose"]
    base = env.unwrapped
    expected = np.zeros((100, 100), np.uint8)
    for action in [1] * 12 + [0] * 4 + [2] * 3 + [0] * 2:
        obs, _, _, _, info = env.step(action)
        x, y, z, yaw = info["pose"]
        camera = Camera((x, y, z), yaw, info["pitch"], base.hfov_deg, 64, 64)
        depth = obs["depth"].astype(np.float64)
        hit = depth > 0
        world = np.asarray(camera.position) + depth[hit][:, None] * camera.pixel_rays()[hit]
        dx, dy = world[:, 0] - x0, world[:, 1] - y0
        forward, left = np.cos(yaw0) * dx + np.sin(yaw0) * dy, -np.sin(yaw0) * dx + np.cos(yaw0) * dy
        up = world[:, 2] - (z0 - base.camera_height)
        cols, rows = np.floor(forward / 0.1).astype(int) + 50, 49 - np.floor(left / 0.1).astype(int)
        inside = (rows >= 0) & (rows < 100) & (cols >= 0) & (cols < 100)
        free, occupied = inside & (up < 0.1), inside & (up >= 0.1) & (up <= 2.0)
        seen_free = np.zeros_like(expected, bool)
        seen_free[rows[free], cols[free]] = True
        expected[seen_free & (expected == 0)] = 1
        expected[rows[occupied], cols[occupied]] = 2
        assert np.mean(obs["map"] == expected) > 0.995    # cells differ only where a point sits on a cell edge
    counts = np.bincount(obs["map"].ravel(), minlength=3)
    assert counts[1] > 300 and counts[2] > 100               # floor and walls around the start
    obs, _ = env.reset(seed=4)
    assert np.bincount(obs["map"].ravel(), minlength=3)[0] > 0.9 * 100 * 100   # one view only
    with pytest.raises(ConfigError, match=r"TopDownMap reads depth and odometry: add \['gps', 'compass'\]"):
        TopDownMap(gym.make("RoomClassifyActive-v0", obs_keys=("depth",), **SMALL))
    with pytest.raises(ConfigError, match="cell_m must be a number, got 'fine'"):
        TopDownMap(env.env, cell_m="fine")
    with pytest.raises(ConfigError, match="size_m / cell_m must give 2 to 4096 cells a side, got 1000 / 0.01 = 100000"):
        TopDownMap(env.env, size_m=1000.0, cell_m=0.01)
    with pytest.raises(ConfigError, match=r"max_height must be within \[0.5, 100.0\], got 0.2"):
        TopDownMap(env.env, floor_band=0.5, max_height=0.2)
    env.close()


def test_poses_do_not_depend_on_the_episode_order():
    env = gym.make("RoomClassify-v0", views_per_room=3, obs_keys=("objects",), **SMALL)
    env.reset(seed=5)
    for _ in range(3):
        env.reset()
    in_order = (env.unwrapped.episode_index, list(env.unwrapped.poses))
    env.reset(seed=5, options={"episode_index": 0})
    env.reset(seed=5, options={"episode_index": 7})
    env.reset(seed=5, options={"episode_index": in_order[0]})
    assert (env.unwrapped.episode_index, list(env.unwrapped.poses)) == in_order
    env.close()


SHUFFLE_SCRIPT = """
import sys, gymnasium as gym, roomenv
env = gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=sys.argv[1], shuffle=True)
print([env.reset(seed=11)[1]["episode_index"]] + [env.reset()[1]["episode_index"] for _ in range(11)])
"""


def test_shuffle_permutes_rooms_by_the_seed_across_processes(tmp_path):
    path = tmp_path / "rooms.jsonl"
    path.write_text("".join(json.dumps({"id": f"r{i}", "room": "kitchen", "objects": ["sink"]}) + "\n"
                            for i in range(12)))
    env = gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(path), shuffle=True)

    def order(seed):
        return [env.reset(seed=seed)[1]["episode_index"]] + [env.reset()[1]["episode_index"] for _ in range(11)]

    first, again, other = order(11), order(11), order(12)
    assert sorted(first) == list(range(12)) and first != list(range(12))   # a permutation, not the file order
    assert first == again and first != other
    run = subprocess.run([sys.executable, "-c", SHUFFLE_SCRIPT, str(path)], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == str(first)
    env.close()


def test_mp3d_room_split_is_disjoint_and_covers_every_room(small_dataset):
    from roomenv.rooms import mp3d_records

    key = lambda r: (r.scene_id, r.room_id)  # noqa: E731
    parts = {s: [key(r) for r in mp3d_records(small_dataset, s)] for s in ("train", "val", "test", "all")}
    train, val, test = (set(parts[s]) for s in ("train", "val", "test"))
    assert not (train & val) and not (train & test) and not (val & test)
    assert train | val | test == set(parts["all"])
    n = len(parts["all"])
    assert len(train) == round(0.4 * n) and len(val) == round(0.6 * n) - round(0.4 * n)


def test_seen_distance_and_seen_in_room_alone_with_a_view_cache(tmp_path):
    """Asked for alone, with a view cache, each caches what it is computed from: the second pass,
    read from the cache, gives what rendering gives."""
    for key in ("seen_distance", "seen_in_room"):
        envs = [gym.make("RoomClassifyActive-v0", obs_keys=(key,), max_steps=6, **SMALL)]
        envs += [gym.make("RoomClassifyActive-v0", obs_keys=(key,), view_cache=str(tmp_path / key), max_steps=6,
                          **SMALL) for _ in range(2)]   # the first fills the cache, the second reads it
        passes = []
        for env in envs:
            env.reset(seed=3)
            passes.append([env.step(1)[0][key] for _ in range(4)])
            env.close()
        np.testing.assert_array_equal(passes[0], passes[1])
        np.testing.assert_array_equal(passes[0], passes[2])


def test_visible_range_counts_only_near_object_pixels(tmp_path):
    kwargs = dict(max_steps=12, obs_keys=("semantic", "depth", "visible_objects"), **SMALL)
    near = gym.make("RoomClassifyActive-v0", visible_range=2.0, **kwargs)
    far = gym.make("RoomClassifyActive-v0", **kwargs)
    cached = gym.make("RoomClassifyActive-v0", visible_range=2.0, view_cache=str(tmp_path), max_steps=12,
                      obs_keys=("visible_objects",), **SMALL)   # depth is rendered (and cached) for the range
    fewer = 0
    for env in (near, far, cached):
        env.reset(seed=4)
    for step in range(12):
        a, b, c = (env.step(1)[0] for env in (near, far, cached))
        base = near.unwrapped
        ids = a["semantic"][(a["semantic"] >= 0) & (a["depth"] <= 2.0)]
        counts = np.bincount(ids, minlength=len(base._id_to_label))
        labels = base._id_to_label[np.flatnonzero(counts >= base.visible_min_pixels)]
        expected = np.zeros_like(a["visible_objects"])
        expected[labels[labels >= 0]] = 1
        np.testing.assert_array_equal(a["visible_objects"], expected)
        np.testing.assert_array_equal(c["visible_objects"], expected)
        assert (a["visible_objects"] <= b["visible_objects"]).all()
        fewer += int(a["visible_objects"].sum() < b["visible_objects"].sum())
    assert fewer >= 3                             # far objects drop out of some views
    for env in (near, far, cached):
        env.close()
    with pytest.raises(ValueError, match="visible_range must be"):
        gym.make("RoomClassifyActive-v0", visible_range=0.0, **SMALL)


def test_visible_and_seen_distance_are_the_nearest_object_of_each_label():
    """visible_distance: per label, the median depth of the nearest visible object's pixels (computed
    here from the semantic and depth images); seen_distance: its running minimum, seen exactly where
    seen_objects is; a view cache without depth still gives the same distances."""
    from roomenv.envs.base import NOT_VISIBLE

    keys = ("semantic", "depth", "visible_objects", "visible_distance", "seen_objects", "seen_distance")
    env = gym.make("RoomClassifyActive-v0", max_steps=12, obs_keys=keys, **SMALL)
    only = gym.make("RoomClassifyActive-v0", max_steps=12, obs_keys=("seen_distance",), **SMALL)
    obs, _ = env.reset(seed=4)
    only.reset(seed=4)
    base = env.unwrapped
    nearest_so_far = np.full(len(base.object_vocabulary), NOT_VISIBLE, np.float32)
    nearer = 0
    for step in range(12):
        if step:
            obs = env.step(1)[0]
            assert (only.step(1)[0]["seen_distance"] == obs["seen_distance"]).all()
        assert env.observation_space.contains(obs)
        expected = np.full(len(base.object_vocabulary), NOT_VISIBLE, np.float32)
        semantic, depth = obs["semantic"], obs["depth"]
        for object_id in np.unique(semantic[semantic >= 0]):
            pixels = semantic == object_id
            label = base._id_to_label[object_id] if object_id < len(base._id_to_label) else -1
            if pixels.sum() >= base.visible_min_pixels and label >= 0:
                expected[label] = min(expected[label], np.median(depth[pixels]))
        np.testing.assert_allclose(obs["visible_distance"], expected, rtol=1e-6)
        np.testing.assert_array_equal(obs["visible_distance"] < NOT_VISIBLE, obs["visible_objects"] == 1)
        nearer += int((expected < nearest_so_far).any() & (nearest_so_far < NOT_VISIBLE).any())
        nearest_so_far = np.minimum(nearest_so_far, expected)
        np.testing.assert_array_equal(obs["seen_distance"], nearest_so_far)
        np.testing.assert_array_equal(obs["seen_distance"] < NOT_VISIBLE, obs["seen_objects"] == 1)
    assert 0 < obs["seen_distance"].min() < 10 and nearer >= 1
    env.close()
    only.close()


def test_visible_in_room_leaves_out_what_is_seen_through_doors():
    """visible_in_room holds visible labels only, seen_in_room is its union; over full turns in the
    test rooms, the labels it leaves out are nearly all of other rooms (no object of the label in the
    agent's room is in view) and it leaves out most of those, which make a fifth of what is seen."""
    keys = ("semantic", "visible_objects", "visible_in_room", "seen_objects", "seen_in_room")
    env = gym.make("RoomClassifyActive-v0", max_steps=13, obs_keys=keys, split="test", resolution=96)
    base = env.unwrapped
    own_kept = own_left_out = other_kept = other_left_out = 0
    for index in range(0, 75, 5):
        obs, info = env.reset(seed=0, options={"episode_index": index})
        union = np.zeros_like(obs["seen_in_room"])
        for step in range(12):
            if step:
                obs = env.step(1)[0]
            assert (obs["visible_in_room"] <= obs["visible_objects"]).all()
            union = np.maximum(union, obs["visible_in_room"])
            np.testing.assert_array_equal(obs["seen_in_room"], union)
            objects = base.simulator().scene.objects
            ids, labels, _ = base.visible_instances(obs["semantic"])
            own = {label for object_id, label in zip(ids, labels) if objects[object_id].room_id == info["room_id"]}
            for label in np.flatnonzero(obs["visible_objects"]):
                kept = bool(obs["visible_in_room"][label])
                if label in own:
                    own_kept, own_left_out = own_kept + kept, own_left_out + (not kept)
                else:
                    other_kept, other_left_out = other_kept + kept, other_left_out + (not kept)
    view, camera = base._view, base.simulator().camera(base.pose)
    odd = view["semantic"].copy()
    odd[:4] = 10 ** 6   # an id no object of the scene has (a mesh's stray faces) is no room surface
    assert base.visible_in_room(odd, view["depth"], camera).shape == obs["visible_in_room"].shape
    env.close()
    assert own_left_out / (own_left_out + other_left_out) < 0.1      # what it leaves out is of other rooms
    assert other_left_out / (other_kept + other_left_out) > 0.7      # and it leaves out most of that
    assert 0.1 < (other_kept + other_left_out) / (own_kept + own_left_out + other_kept + other_left_out) < 0.4
    assert other_left_out >= 20


def test_active_env_observes_only_what_the_camera_has_shown():
    env = gym.make("RoomClassifyActive-v0", max_steps=12, obs_keys=("semantic", "visible_objects", "seen_objects",
                                                                    "steps"), **SMALL)
    obs, _ = env.reset(seed=1)
    union = obs["visible_objects"].copy()
    assert (obs["seen_objects"] == union).all() and obs["steps"].tolist() == [0]
    grew = False
    for step in range(1, 12):
        obs, *_, truncated, _ = env.step(1)     # turn in place: new views
        assert env.observation_space.contains(obs)
        assert obs["steps"].tolist() == [step]
        union = np.maximum(union, obs["visible_objects"])
        grew |= obs["seen_objects"].sum() > obs["visible_objects"].sum()
        np.testing.assert_array_equal(obs["seen_objects"], union)
    assert grew                                 # something seen earlier is out of view now
    env.close()
    default = gym.make("RoomClassifyActive-v0", **SMALL)
    assert sorted(default.observation_space.spaces) == ["rgb", "seen_objects", "steps", "visible_objects"]
    default.close()
    with pytest.raises(ValueError, match=r"has no \['objects'\] observations: the agent knows only what its camera"):
        gym.make("RoomClassifyActive-v0", obs_keys=("rgb", "objects"), **SMALL)


def test_a_heading_just_under_pi_stays_under_pi_in_float32():
    """(float32 rounds pi - 1e-9 up to 3.1415927, which is over pi.)"""
    from roomenv.sim.freespace import Pose

    env = gym.make("RoomClassifyActive-v0", obs_keys=("gps", "compass"), **SMALL)
    env.reset(seed=0)
    base = env.unwrapped
    for turn in (math.pi - 1e-9, -math.pi, math.pi + 1e-9, 0.5):
        base.start_pose = Pose(0.0, 0.0, 1.5, 0.0)
        base.pose = Pose(0.0, 0.0, 1.5, turn)
        heading = float(base.odometry()[1][0])
        assert -math.pi <= heading < math.pi and math.cos(heading) == pytest.approx(math.cos(turn), abs=1e-6)
    env.close()
