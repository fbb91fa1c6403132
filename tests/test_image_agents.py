"""The image agents on rendered views of built-in houses (and synthetic images), the view cache
and the visible_objects observation."""

import numpy as np
import pytest

import gymnasium as gym
import roomenv  # noqa: F401
from agents import make_agent
from agents.color_histogram import colour_histogram
from roomenv import labels

pytestmark = pytest.mark.slow
ROOMS = labels.ROOM_LABELS
VOCAB = labels.vocabulary("nyuClass")
KITCHEN, BATHROOM = ROOMS.index("kitchen"), ROOMS.index("bathroom")


def coloured_views(n, colour, seed):
    rng = np.random.default_rng(seed)
    base = np.array(colour, dtype=np.float64)
    return [{"rgb": np.clip(base + rng.normal(0, 20, (48, 48, 3)), 0, 255).astype(np.uint8)} for _ in range(n)]


def test_colour_histogram_features():
    red = np.zeros((10, 10, 3), np.uint8)
    red[..., 0] = 250
    features = colour_histogram(red)
    assert features.shape == (64 + 48,) and features.sum() == pytest.approx(4.0)   # joint + 3 channels, fractions
    assert features[3 * 16] == 1.0           # every pixel in the joint bin (r=3, g=0, b=0)


def test_colour_histogram_and_cnn_learn_colour_separated_rooms(tmp_path):
    train = [(v, KITCHEN) for v in coloured_views(12, (200, 60, 40), 0)] + \
        [(v, BATHROOM) for v in coloured_views(12, (60, 90, 210), 1)]
    probes = coloured_views(3, (200, 60, 40), 2) + coloured_views(3, (60, 90, 210), 3)
    for name in ("color-histogram", "cnn", "cnn-scratch"):
        agent = make_agent(name, ROOMS, VOCAB, "nyuClass", progress=False).fit(train)
        scores = agent.batch_scores(probes)
        assert scores.shape == (6, len(ROOMS))
        assert list(scores.argmax(axis=1)) == [KITCHEN] * 3 + [BATHROOM] * 3, name
        np.testing.assert_allclose(agent.scores(probes[0]), scores[0], atol=1e-6)
        agent.save(tmp_path / f"{name}.pkl")
        np.testing.assert_allclose(type(agent).load(tmp_path / f"{name}.pkl").batch_scores(probes), scores, atol=1e-5)


def test_agents_refuse_observations_without_what_they_read():
    train = [(v, KITCHEN) for v in coloured_views(4, (200, 60, 40), 0)] + \
        [(v, BATHROOM) for v in coloured_views(4, (60, 90, 210), 1)]
    agent = make_agent("color-histogram", ROOMS, VOCAB, "nyuClass", progress=False).fit(train)
    no_rgb = {"depth": np.ones((8, 8), np.float32), "objects": np.zeros(len(VOCAB), np.int8)}
    with pytest.raises(ValueError, match=r"agent 'color-histogram' reads 'rgb' images, but the observation has "
                                         r"only \['depth', 'objects'\]: render 'rgb' too"):
        agent.batch_scores(coloured_views(1, (0, 0, 0), 2) + [no_rgb])
    depth = make_agent("depth-geometry", ROOMS, VOCAB, "nyuClass", progress=False)
    with pytest.raises(ValueError, match="agent 'depth-geometry' reads 'depth' images"):
        depth.inputs(coloured_views(1, (0, 0, 0), 2))
    with pytest.raises(ValueError, match=r"agent 'logreg' reads the objects, but the observation has only \['rgb'\]"):
        make_agent("logreg", ROOMS, VOCAB, "nyuClass").multi_hot(coloured_views(1, (0, 0, 0), 2)[0])


def test_cnn_pretrained_and_scratch_features_differ_and_are_cached():
    from agents.image_features import ImageBackbone

    images = [v["rgb"] for v in coloured_views(3, (120, 120, 120), 4)]
    pretrained, scratch = ImageBackbone("imagenet"), ImageBackbone("random")
    a, b = pretrained.features(images), scratch.features(images)
    assert a.shape == b.shape == (3, 1280) and not np.allclose(a, b)
    np.testing.assert_array_equal(pretrained.features(images[:1]), a[:1])     # from the cache


def test_imagenet_weights_recognise_a_photo():
    """The offline ImageNet weights are the real ones, read with the input scaling they were trained
    with: a photo (matplotlib's sample of Grace Hopper in uniform) comes out as ImageNet class 652,
    "military uniform"; random weights do not."""
    import torch
    from matplotlib import cbook
    from PIL import Image

    from agents.image_features import build_network, preprocess

    photo = np.asarray(Image.open(cbook.get_sample_data("grace_hopper.jpg")).convert("RGB").resize((224, 224)))
    with torch.inference_mode():
        pretrained = build_network("imagenet")(preprocess([photo])).softmax(-1)[0]
        scratch = build_network("random")(preprocess([photo])).softmax(-1)[0]
    assert int(pretrained.argmax()) == 652 and float(pretrained[652]) > 0.5
    assert float(scratch.max()) < 0.1


def test_cnn_paper_schedule_fine_tunes_all_weights():
    agent = make_agent("cnn", ROOMS, VOCAB, "nyuClass", paper=True, epochs=1, batch_size=4, progress=False)
    train = [(v, KITCHEN) for v in coloured_views(4, (200, 60, 40), 0)]
    before = {k: v.clone() for k, v in agent.backbone.network.state_dict().items() if "_blocks.0." in k}
    agent.fit(train)
    after = agent.network.state_dict()
    assert any(not np.allclose(before[k].numpy(), after[k].numpy()) for k in before)   # early blocks trained too
    assert agent.batch_scores(coloured_views(2, (200, 60, 40), 5)).shape == (2, len(ROOMS))


def wall_views(n, metres, seed, size=48):
    """Depth views of a wall facing the camera at about ``metres`` (a small room or a long one)."""
    rng = np.random.default_rng(seed)
    return [{"depth": np.full((size, size), metres * rng.uniform(0.9, 1.1), np.float32)} for _ in range(n)]


def test_depth_geometry_measures_a_wall():
    from agents.depth_geometry import N_FEATURES, depth_geometry

    features = depth_geometry(np.full((224, 224), 2.0, np.float32))
    assert features.shape == (N_FEATURES,)
    np.testing.assert_array_equal(features, depth_geometry(np.full((112, 112), 2.0, np.float32)))  # any resolution
    bins = np.linspace(np.log(0.1), np.log(12.0), 13)
    assert features[np.searchsorted(bins, np.log(2.0)) - 1] == 1.0        # every depth in the 2 m bin
    percentiles = features[24:30]                                          # horizontal distance, 5th..100th
    assert percentiles[0] == pytest.approx(2.0, abs=0.01) and percentiles[-1] == pytest.approx(2 * np.sqrt(2), abs=0.1)
    np.testing.assert_allclose(features[30:38], 2.0)                       # the middle rows' profile
    left, right, width, hit = features[38:]
    assert left == pytest.approx(-1.92, abs=0.03) and right == pytest.approx(1.92, abs=0.03)   # 90 degrees at 2 m
    assert width == pytest.approx(right - left) and hit == 1.0
    empty = depth_geometry(np.zeros((32, 32), np.float32))                 # nothing hit: finite, hit fraction 0
    assert np.isfinite(empty).all() and empty[-1] == 0.0
    with pytest.raises(ValueError, match=r"needs an \(H, W\) depth image, got shape \(4, 4, 3\)"):
        depth_geometry(np.ones((4, 4, 3)))


def test_depth_geometry_agent_tells_small_rooms_from_large_ones():
    train = [(v, BATHROOM) for v in wall_views(12, 1.2, 0)] + [(v, KITCHEN) for v in wall_views(12, 4.0, 1)]
    agent = make_agent("depth-geometry", ROOMS, VOCAB, "nyuClass", progress=False).fit(train)
    assert agent.needs == ("depth",)
    probes = wall_views(3, 1.2, 2) + wall_views(3, 4.0, 3)
    assert agent.batch_scores(probes).argmax(axis=1).tolist() == [BATHROOM] * 3 + [KITCHEN] * 3


def test_fused_reads_depth_images_and_objects(tmp_path):
    def views(objects, metres=2.0, colour=(128, 128, 128), n=12, seed=0):
        hot = np.isin(VOCAB, objects).astype(np.int8)
        return [{**v, **d, "objects": hot} for v, d in zip(coloured_views(n, colour, seed), wall_views(n, metres, seed))]

    # the same views in both rooms: only the objects tell them apart
    train = [(v, KITCHEN) for v in views(["stove"])] + [(v, BATHROOM) for v in views(["toilet"])]
    agent = make_agent("fused", ROOMS, VOCAB, "nyuClass", progress=False).fit(train)
    assert agent.needs == ("depth", "objects")           # the RGB network is off by default
    assert agent.batch_scores(views(["stove"], n=2)).argmax(axis=1).tolist() == [KITCHEN] * 2
    assert agent.batch_scores(views(["toilet"], n=2)).argmax(axis=1).tolist() == [BATHROOM] * 2
    # the same objects: only the depth tells them apart
    train = [(v, KITCHEN) for v in views(["door"], 4.0, seed=4)] + [(v, BATHROOM) for v in views(["door"], 1.2, seed=5)]
    agent = make_agent("fused", ROOMS, VOCAB, "nyuClass", progress=False).fit(train)
    probes = views(["door"], 1.2, n=2, seed=6) + views(["door"], 4.0, n=2, seed=7)
    scores = agent.batch_scores(probes)
    assert scores.argmax(axis=1).tolist() == [BATHROOM] * 2 + [KITCHEN] * 2
    agent.save(tmp_path / "fused.pkl")
    np.testing.assert_allclose(type(agent).load(tmp_path / "fused.pkl").batch_scores(probes), scores)
    # the same objects and depth: only the colours tell them apart, with the RGB expert on
    train = [(v, KITCHEN) for v in views(["door"], colour=(200, 60, 40), seed=4)] + \
        [(v, BATHROOM) for v in views(["door"], colour=(60, 90, 210), seed=5)]
    agent = make_agent("fused", ROOMS, VOCAB, "nyuClass", image_weight=0.3, depth_weight=0, progress=False).fit(train)
    assert agent.needs == ("objects", "rgb")
    assert agent.batch_scores(views(["door"], colour=(60, 90, 210), n=2, seed=6)).argmax(axis=1).tolist() == [BATHROOM] * 2
    with pytest.raises(ValueError, match="fused has no paper schedule"):
        make_agent("fused", ROOMS, VOCAB, "nyuClass", paper=True)
    with pytest.raises(ValueError, match="fused needs a view expert: depth_weight or image_weight above 0"):
        make_agent("fused", ROOMS, VOCAB, "nyuClass", depth_weight=0)
    # the RGB expert's options are checked even while it is off (image_weight 0), not silently ignored
    with pytest.raises(ValueError, match=r"dtype must be one of \['auto', 'float32', 'bfloat16'\], got 'float8'"):
        make_agent("fused", ROOMS, VOCAB, "nyuClass", dtype="float8")
    with pytest.raises(ValueError, match="C must be >= 1e-06, got 1e-09"):
        make_agent("fused", ROOMS, VOCAB, "nyuClass", C=1e-9)


def test_fused_with_the_in_room_object_expert_leaves_out_what_the_doors_show(tmp_path):
    """``objects="logreg-in-room"``: the objects expert reads only the labels seen in the agent's own
    room (``seen_in_room``), so a toilet seen through a kitchen's door does not make it a bathroom."""
    from roomenv.wrappers import belief_seen_keys

    def views(objects, in_room, n=12, seed=0):
        seen = np.isin(VOCAB, objects).astype(np.int8)
        extra = {"seen_in_room": np.isin(VOCAB, in_room).astype(np.int8),
                 "seen_distance": np.where(seen > 0, 1.0, np.inf).astype(np.float32)}
        return [{**d, "objects": seen, **extra} for d in wall_views(n, 2.0, seed)]   # one depth for both rooms

    train = [(v, KITCHEN) for v in views(["stove"], ["stove"])] + \
        [(v, BATHROOM) for v in views(["toilet", "stove"], ["toilet"])]   # a stove seen through the door
    probe = views(["stove", "toilet"], ["stove"], n=2, seed=6)          # a kitchen with a toilet beyond its door
    in_room = make_agent("fused", ROOMS, VOCAB, "nyuClass", objects="logreg-in-room", progress=False).fit(train)
    every_label = make_agent("fused", ROOMS, VOCAB, "nyuClass", progress=False).fit(train)
    assert in_room.needs == ("depth", "objects", "seen_distance", "seen_in_room")
    assert belief_seen_keys(in_room) == ("seen_distance", "seen_in_room")   # what its partial views record
    assert in_room.batch_scores(probe).argmax(axis=1).tolist() == [KITCHEN] * 2
    assert every_label.batch_scores(probe).argmax(axis=1).tolist() == [BATHROOM] * 2
    # a belief scores the same views again as more is seen: each view's depth term is kept, the objects
    # term is not
    assert len(in_room._view_cache) == 2
    toilet_in_room = [{**v, "seen_in_room": np.isin(VOCAB, ["toilet"]).astype(np.int8)} for v in probe]
    kept = in_room.batch_scores(toilet_in_room)
    assert kept.argmax(axis=1).tolist() == [BATHROOM] * 2 and len(in_room._view_cache) == 2
    in_room._view_cache = None
    np.testing.assert_allclose(in_room.batch_scores(toilet_in_room), kept)
    in_room.save(tmp_path / "in_room.pkl")
    np.testing.assert_allclose(type(in_room).load(tmp_path / "in_room.pkl").batch_scores(probe),
                               in_room.batch_scores(probe))
    # a fused agent saved before the option existed loads with the multi-hot expert it was trained with
    state = {k: v for k, v in every_label.__getstate__().items() if k not in ("objects", "object_expert")}
    old = type(every_label).__new__(type(every_label))
    old.__setstate__(state)
    assert old.objects == "logreg"
    np.testing.assert_allclose(old.batch_scores(probe), every_label.batch_scores(probe))
    with pytest.raises(ValueError, match="fused: option 'objects' must be one of logreg, logreg-nearby, "
                                         "logreg-in-room, got 'clip'"):
        make_agent("fused", ROOMS, VOCAB, "nyuClass", objects="clip")


def test_visible_objects_observation_agrees_with_the_semantic_image():
    env = gym.make("RoomClassify-v0", split="test", resolution=64, views_per_room=3,
                   obs_keys=("semantic", "visible_objects", "objects"), visible_min_pixels=5)
    base = env.unwrapped
    obs, _ = env.reset(seed=0, options={"episode_index": 2})
    for _ in range(3):
        scene = base.simulator().scene
        ids, counts = np.unique(obs["semantic"][obs["semantic"] >= 0], return_counts=True)
        expected = {o.label("nyuClass") for o in scene.objects
                    if o.id in set(ids[counts >= 5]) and o.label("nyuClass") is not None}
        assert {VOCAB[i] for i in np.flatnonzero(obs["visible_objects"])} == expected
        if base.view_index + 1 < base.n_views:
            obs, *_ = env.step(0)
    env.close()


def test_visible_objects_agent_uses_what_the_view_shows():
    hot = lambda *names: np.isin(VOCAB, names).astype(np.int8)  # noqa: E731
    rooms = [({"objects": hot("stove", "sink", "door")}, KITCHEN)] * 5 + [({"objects": hot("toilet", "sink")}, BATHROOM)] * 5
    agent = make_agent("visible-objects", ROOMS, VOCAB, "nyuClass").fit(rooms)
    assert agent.trains_on == "rooms"
    assert agent.act({"visible_objects": hot("stove")}) == KITCHEN
    assert agent.act({"visible_objects": hot("toilet")}) == BATHROOM
    with pytest.raises(ValueError, match="needs a language agent"):
        make_agent("visible-objects", ROOMS, VOCAB, "nyuClass", agent="cnn")


def test_view_cache_renders_once_and_gives_the_same_views(tmp_path):
    kwargs = dict(split="test", resolution=48, views_per_room=2, obs_keys=("rgb", "semantic"),
                  view_cache=str(tmp_path / "views"))
    first = gym.make("RoomClassify-v0", **kwargs)
    obs, _ = first.reset(seed=0, options={"episode_index": 1})
    views = [obs] + [first.step(0)[0]]
    assert first.unwrapped.simulator().view_cache.misses == 2
    files = sorted((tmp_path / "views").rglob("*.npz"))
    assert len(files) == 2
    second = gym.make("RoomClassify-v0", **kwargs)
    obs, _ = second.reset(seed=0, options={"episode_index": 1})
    again = [obs] + [second.step(0)[0]]
    cache = second.unwrapped.simulator().view_cache
    assert (cache.hits, cache.misses) == (2, 0)
    for a, b in zip(views, again):
        np.testing.assert_array_equal(a["rgb"], b["rgb"])
        np.testing.assert_array_equal(a["semantic"], b["semantic"])
    uncached = gym.make("RoomClassify-v0", **{**kwargs, "view_cache": None})
    obs, _ = uncached.reset(seed=0, options={"episode_index": 1})
    np.testing.assert_array_equal(obs["rgb"], views[0]["rgb"])
    files[0].write_bytes(b"broken")          # a damaged file is rendered again
    third = gym.make("RoomClassify-v0", **kwargs)
    third.reset(seed=0, options={"episode_index": 1})
    third.step(0)
    assert third.unwrapped.simulator().view_cache.misses == 1
    for env in (first, second, uncached, third):
        env.close()


def test_view_stride_takes_every_nth_pose():
    env = gym.make("RoomClassify-v0", split="test", resolution=32, views_per_room=100, obs_keys=("objects",))
    env.reset(seed=0, options={"episode_index": 0})
    every = list(env.unwrapped.poses)
    strided = gym.make("RoomClassify-v0", split="test", resolution=32, views_per_room=5, view_stride=4,
                       obs_keys=("objects",))
    strided.reset(seed=0, options={"episode_index": 0})
    assert list(strided.unwrapped.poses) == every[::4][:5]
    env.close()
    strided.close()


def test_room_lighting_is_per_room_deterministic_and_bounded():
    from roomenv.sim.lighting import apply_light, room_light_gain

    a, again, other = (room_light_gain("procedural_000032", r, 0.3) for r in (1, 1, 2))
    np.testing.assert_array_equal(a, again)
    assert not np.allclose(a, other)
    gains = np.stack([room_light_gain("s", r, 0.3) for r in range(200)])
    assert gains.min() >= 0.7 * 0.85 - 1e-9 and gains.max() <= 1.3 * 1.15 + 1e-9 and gains.std() > 0.05
    np.testing.assert_array_equal(room_light_gain("s", 0, 0.0), np.ones(3))
    white = np.full((2, 2, 3), 250, np.uint8)
    assert apply_light(white, np.array([1.2, 1.0, 0.5])).tolist()[0][0] == [255, 250, 125]


def test_env_applies_the_rooms_light_to_rgb_only():
    from roomenv.sim.lighting import apply_light, room_light_gain

    kwargs = dict(split="test", resolution=48, views_per_room=1, obs_keys=("rgb", "semantic"))
    plain = gym.make("RoomClassify-v0", lighting_jitter=0.0, **kwargs)
    lit = gym.make("RoomClassify-v0", **kwargs)
    assert lit.unwrapped.lighting_jitter == 0.3
    for index in (0, 3):
        raw, info = plain.reset(seed=0, options={"episode_index": index})
        obs, _ = lit.reset(seed=0, options={"episode_index": index})
        gain = room_light_gain(info["scene_id"], info["room_id"], 0.3)
        np.testing.assert_array_equal(obs["rgb"], apply_light(raw["rgb"], gain))
        np.testing.assert_array_equal(obs["semantic"], raw["semantic"])
    with pytest.raises(ValueError, match="lighting_jitter must be within"):
        gym.make("RoomClassify-v0", lighting_jitter=2.0, **kwargs)
    plain.close()
    lit.close()


def test_fine_tuning_shuffles_the_stream_within_a_bounded_buffer():
    from agents.cnn import shuffled

    stream = list(range(100))
    out = list(shuffled(iter(stream), 10, np.random.default_rng(0)))
    assert sorted(out) == stream and out != stream                          # every item once, in a new order
    assert out == list(shuffled(iter(stream), 10, np.random.default_rng(0)))  # seeded
    # a buffer of 10 holds no more than 10 items: item k comes out after at most k + 10 items went in
    pulled, held = [], []

    def source():
        for item in stream:
            held.append(len(held) - len(pulled))
            yield item

    for item in shuffled(source(), 10, np.random.default_rng(1)):
        pulled.append(item)
    assert max(held) <= 10
    # one "room" of ten views per label: batches mix labels
    rooms = [(n, n // 10) for n in range(100)]
    first = [label for _, label in list(shuffled(iter(rooms), 40, np.random.default_rng(0)))[:10]]
    assert len(set(first)) >= 3
