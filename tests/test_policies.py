"""The belief wrapper and the scripted policies of the active env."""

import csv
import hashlib
import json
import tempfile
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import roomenv  # noqa: F401
from agents.baselines import LogRegAgent
from agents.policies import make_policy
from agents.ppo_features import AnswerFromBelief, PolicyFeatures
from roomenv.errors import ConfigError
from roomenv.wrappers import RoomBelief, SB3Observation

pytestmark = pytest.mark.slow
SMALL = dict(split="test", resolution=32)


@pytest.fixture(scope="module")
def belief_agent():
    """A logistic regression on whole training rooms' objects (the default belief of the issue)."""
    rooms = gym.make("RoomClassify-v0", split="train", obs_keys=("objects",))
    base = rooms.unwrapped
    examples = [(base.language_observation(i), base.room_labels.index(r.label)) for i, r in enumerate(base.records)]
    return LogRegAgent.for_env(rooms).fit(examples)


@pytest.fixture(scope="module")
def belief_file(belief_agent, tmp_path_factory):
    """``belief_agent`` saved as an agent file, for the CLI's --belief-file (no partial views to render)."""
    import zipfile

    path = tmp_path_factory.mktemp("belief") / "rooms.agent"
    belief_agent.save(path)
    # its zip entries dated 1980, so that its bytes are never those of the agent saved again now (a
    # save within the same two seconds would otherwise write the very same bytes)
    with zipfile.ZipFile(path) as saved:
        entries = [(info.filename, saved.read(info)) for info in saved.infolist()]
    with zipfile.ZipFile(path, "w") as rewritten:
        for name, data in entries:
            rewritten.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), data)
    return path


def make_env(belief_agent, **kwargs):
    env = gym.make("RoomClassifyActive-v0", **{**SMALL, "obs_keys": ("rgb", "visible_objects", "seen_objects",
                                                                       "steps"), **kwargs})
    return RoomBelief(env, belief_agent)


def test_belief_wrapper_passes_the_checkers(belief_agent):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make_env(belief_agent)
    check_env(env, skip_render_check=True)
    sb3_check_env(SB3Observation(env), warn=True)
    env.close()


def test_belief_of_another_label_space_is_refused_by_name():
    rooms = gym.make("RoomClassify-v0", split="train", obs_keys=("objects",), label_space="mpcat40").unwrapped
    mpcat40 = LogRegAgent(rooms.room_labels, rooms.object_vocabulary, "mpcat40")
    env = gym.make("RoomClassifyActive-v0", **SMALL, obs_keys=("seen_objects", "steps"))   # nyuClass
    with pytest.raises(ConfigError, match=r"RoomBelief's agent 'logreg' has another object_vocabulary than the env "
                                          r"\(35 labels, label space 'mpcat40', against 206, 'nyuClass'\)"):
        RoomBelief(env, mpcat40)
    env.close()


def test_belief_changes_only_when_something_new_is_seen(belief_agent):
    env = make_env(belief_agent, max_steps=14)
    obs, _ = env.reset(seed=3)
    assert obs["belief"].shape == (23,) and np.exp(obs["belief"]).sum() == pytest.approx(1.0, abs=1e-3)
    changes = 0
    for _ in range(13):
        new, *_ = env.step(1)
        if (new["seen_objects"] == obs["seen_objects"]).all():
            np.testing.assert_array_equal(new["belief"], obs["belief"])
        elif not np.array_equal(new["belief"], obs["belief"]):
            changes += 1
        obs = new
    assert changes >= 1
    expected = belief_agent.scores({"objects": obs["seen_objects"]})
    np.testing.assert_allclose(obs["belief"], np.clip(expected, -30, 0), atol=1e-5)
    env.close()


def test_partial_view_examples_are_each_turns_seen_objects(few_rooms):
    from eval.policy_eval import partial_view_examples

    examples = partial_view_examples("test", starts=2, seed=5, progress=False, resolution=32)
    env = gym.make("RoomClassifyActive-v0", **SMALL, max_steps=20, obs_keys=("seen_objects",))
    n_rooms = min(few_rooms, len(env.unwrapped.records))
    assert len(examples) == 2 * n_rooms * 13                  # per room and start: the first view, 12 turns
    # the second start pose of room 3, step by step, as an episode with the same seed shows it
    first = (n_rooms + 3) * 13
    obs, info = env.reset(seed=6, options={"episode_index": 3})
    seen = [obs["seen_objects"]] + [env.step(1)[0]["seen_objects"] for _ in range(12)]
    for (example, label), expected in zip(examples[first:first + 13], seen):
        np.testing.assert_array_equal(example["objects"], expected)
        assert label == info["label_indices"][0]
    sizes = [int(e["objects"].sum()) for e, _ in examples[first:first + 13]]
    assert sizes == sorted(sizes) and sizes[-1] > sizes[0]     # a union: it only grows
    env.close()


def test_the_beliefs_turns_are_whole_whatever_the_policies_max_steps():
    """The belief's partial views are a full turn per start even where the policies' env cuts
    episodes off sooner (--max-steps 8 once failed: 'episode is over')."""
    from itertools import islice

    from eval.policy_eval import _turns_in_place

    turns = _turns_in_place("test", 1, 0, False, (), {"max_steps": 8, "resolution": 32})
    first = list(islice(turns, 13))   # the first start's 13 steps (its first view and 12 turns)
    turns.close()
    assert len({scene for scene, _ in first}) == 1 and len({label for _, (_, label) in first}) == 1
    seen = [example["objects"] for _, (example, _) in first]
    assert all((later >= earlier).all() for earlier, later in zip(seen, seen[1:])) and seen[-1].sum() > seen[0].sum()


def test_belief_data_must_be_views_or_rooms():
    from eval.policy_eval import fit_belief_agent

    with pytest.raises(ValueError, match="belief data must be one of views, rooms, got 'pixels'"):
        fit_belief_agent(data="pixels")
    with pytest.raises(ValueError, match=r"the belief's agent reads what has been seen \('objects', optionally "
                       r"seen_distance, seen_in_room, and the views: rgb, depth, semantic\); 'graphsage' reads "
                       r"\['object_labels', 'object_mask'\]"):
        fit_belief_agent("graphsage", split="test", data="rooms", progress=False)
    with pytest.raises(ValueError, match=r"'cnn' reads \['rgb'\]"):      # views without what has been seen
        fit_belief_agent("cnn", split="test", data="rooms", progress=False)
    with pytest.raises(ValueError, match=r"the belief 'fused' reads \['depth'\]: it trains on partial views"):
        fit_belief_agent("fused", split="test", data="rooms", progress=False)
    with pytest.raises(ValueError, match=r"the belief 'logreg-nearby' reads \['seen_distance'\]: it trains on partial"):
        fit_belief_agent("logreg-nearby", split="test", data="rooms", progress=False)


def test_a_belief_that_reads_how_near_things_were_seen(few_rooms):
    """``logreg-nearby`` as the belief: trained on partial views that carry each step's seen_distance;
    in the env its belief is its scores for what has been seen and how near, and it changes when
    something is seen for the first time or nearer than before, never otherwise."""
    from eval.policy_eval import fit_belief_agent, make_active_env, partial_view_examples

    examples = partial_view_examples("test", starts=1, seed=5, progress=False, keys=("seen_distance",),
                                     resolution=32)
    first, _ = examples[0]
    assert sorted(first) == ["objects", "seen_distance"]
    np.testing.assert_array_equal(first["seen_distance"] < 1000, first["objects"] == 1)
    agent = fit_belief_agent("logreg-nearby", split="test", progress=False, view_env={"resolution": 32})
    env = make_active_env("test", agent, resolution=32, max_steps=14, progress=False)
    assert "seen_distance" in env.observation_space.spaces
    obs, _ = env.reset(seed=1)
    changes = nearer_only = 0
    for action in (0, 0, 1, 0, 0, 1, 1, 0, 0, 2, 0, 0, 1):   # walking brings things nearer
        new, *_ = env.step(action)
        same_objects = (new["seen_objects"] == obs["seen_objects"]).all()
        if same_objects and (new["seen_distance"] == obs["seen_distance"]).all():
            np.testing.assert_array_equal(new["belief"], obs["belief"])
        elif not np.array_equal(new["belief"], obs["belief"]):
            changes += 1
            nearer_only += int(same_objects)
        np.testing.assert_allclose(new["belief"], np.clip(agent.scores({**new, "objects": new["seen_objects"]}),
                                                          -30, 0), atol=1e-5)
        obs = new
    assert changes >= 4 and nearer_only >= 2
    env.close()


def test_a_belief_that_reads_depth_sums_the_views_seen(few_rooms):
    """``fused`` (objects x depth) as the belief: trained on the partial views of a turn in place with
    their depth images, it scores every distinct view of the episode with the objects seen so far."""
    from eval.policy_eval import PartialViews, fit_belief_agent, partial_view_examples

    views = PartialViews("test", ("depth",), starts=1, seed=5, progress=False, resolution=32)
    objects_only = partial_view_examples("test", starts=1, seed=5, progress=False, resolution=32)
    assert len(views) == len(objects_only)
    for (view, label), (expected, expected_label) in zip(views, objects_only[:26]):   # rendered anew, the same
        np.testing.assert_array_equal(view["objects"], expected["objects"])
        assert label == expected_label and view["depth"].shape == (32, 32)
    env = gym.make("RoomClassifyActive-v0", **SMALL, obs_keys=("seen_objects", "steps"))
    agent = fit_belief_agent("fused", split="test", progress=False, view_env={"resolution": 32}, object_C=0.1)
    assert agent.object_C == 0.1 and agent.objects_model is not None
    with pytest.raises(ValueError, match=r"RoomBelief's agent reads \['depth'\], which the env does not observe"):
        RoomBelief(env, agent)
    env = RoomBelief(gym.make("RoomClassifyActive-v0", **SMALL, obs_keys=("seen_objects", "steps", "depth")), agent)
    obs, _ = env.reset(seed=2)
    seen_views = [obs["depth"]]
    for _ in range(3):
        obs, *_ = env.step(1)
        seen_views.append(obs["depth"])
    total = sum(agent.scores({"depth": d, "objects": obs["seen_objects"]}) for d in seen_views)
    np.testing.assert_allclose(obs["belief"], np.clip(total - np.logaddexp.reduce(total), -30, 0), atol=1e-4)
    raw = {k: v for k, v in obs.items() if k != "belief"}
    np.testing.assert_array_equal(env.observation(raw)["belief"], obs["belief"])   # the same view counts once
    obs, _ = env.reset(seed=2)                                                     # a new episode starts afresh
    first = agent.scores({"depth": obs["depth"], "objects": obs["seen_objects"]})
    np.testing.assert_allclose(obs["belief"], np.clip(first, -30, 0), atol=1e-4)
    env.close()


def test_a_belief_that_reads_views_and_distances_gets_both_for_every_view():
    class NearestLabelPerView:
        """Scores each view by how near the nearest thing seen so far is, and by its mean depth."""
        needs = ("objects", "seen_distance", "depth")

        def scores(self, obs):
            nearest, depth = float(np.min(obs["seen_distance"])), float(np.mean(obs["depth"]))
            return np.log(np.full(23, 1 / 23)) + np.eye(23)[0] * nearest + np.eye(23)[1] * depth

    env = gym.make("RoomClassifyActive-v0", **SMALL, max_steps=6,
                   obs_keys=("seen_objects", "seen_distance", "depth", "steps"))
    env = RoomBelief(env, NearestLabelPerView())
    obs, _ = env.reset(seed=1)
    depths = [float(np.mean(obs["depth"]))]
    for action in (0, 1, 0):
        obs, *_ = env.step(action)
        depths.append(float(np.mean(obs["depth"])))
    total = np.zeros(23)
    total[0] = len(depths) * float(np.min(obs["seen_distance"]))   # every view read with the distances so far
    total[1] = sum(depths)
    total = total - total.max()
    np.testing.assert_allclose(obs["belief"], total - np.log(np.exp(total).sum()), rtol=1e-4, atol=1e-4)
    env.close()


def test_a_view_belief_scores_each_view_once_until_something_new_is_seen():
    class CountingViews:
        """The mean depth of a view, and how many objects were seen; counts the views it reads."""
        needs = ("objects", "depth")

        def __init__(self):
            self.reads = 0

        def scores(self, obs):
            self.reads += 1
            return np.log(np.full(23, 1 / 23)) + np.eye(23)[0] * float(np.mean(obs["depth"])) \
                + np.eye(23)[1] * float(np.sum(obs["objects"]))

    agent = CountingViews()
    env = RoomBelief(gym.make("RoomClassifyActive-v0", **SMALL, max_steps=14,
                              obs_keys=("seen_objects", "depth", "steps")), agent)
    obs, _ = env.reset(seed=3)
    views = {obs["depth"].tobytes(): float(np.mean(obs["depth"]))}   # the distinct views seen so far
    expected_reads, seen_before = 1, obs["seen_objects"].copy()
    for _ in range(12):   # the twelfth turn faces the start again: a view already seen
        obs, *_ = env.step(1)
        new_view = obs["depth"].tobytes() not in views
        views.setdefault(obs["depth"].tobytes(), float(np.mean(obs["depth"])))
        new_objects = not np.array_equal(obs["seen_objects"], seen_before)
        # everything again with the new objects, else only the new view, if any
        expected_reads += len(views) if new_objects else int(new_view)
        seen_before = obs["seen_objects"].copy()
        depths = list(views.values())
        total = np.zeros(23)
        total[0], total[1] = sum(depths), len(depths) * float(np.sum(obs["seen_objects"]))
        total -= total.max()
        np.testing.assert_allclose(obs["belief"], np.clip(total - np.log(np.exp(total).sum()), -30, 0), atol=1e-4)
        assert agent.reads == expected_reads
    assert expected_reads < sum(range(1, 14))   # fewer than scoring every view at every step
    env.close()


def run(env, policy, seed):
    obs, start = env.reset(seed=seed)
    run.start_yaw = start["pose"][3]
    policy.reset()
    actions, done = [], False
    while not done:
        action = policy.act(obs)
        actions.append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return actions, info


def test_scripted_policies(belief_agent):
    env = make_env(belief_agent, max_steps=20)
    n_moves = env.unwrapped.n_moves
    actions, info = run(env, make_policy("rotate", env), seed=0)
    assert actions[:12] == [1] * 12 and len(actions) == 13 and actions[12] >= n_moves    # 12 x 30 degrees
    turned = (info["pose"][3] - run.start_yaw) % (2 * np.pi)
    assert min(turned, 2 * np.pi - turned) == pytest.approx(0.0, abs=1e-9)        # a full turn
    actions, _ = run(env, make_policy("answer-now", env), seed=0)
    assert len(actions) == 1 and actions[0] >= n_moves
    first, _ = run(env, make_policy("random-walk", env, budget=5, seed=1), seed=0)
    again, _ = run(env, make_policy("random-walk", env, budget=5, seed=1), seed=0)
    assert first == again and len(first) == 6 and all(a < n_moves for a in first[:5])
    env.close()
    with pytest.raises(ValueError, match="unknown policy 'ppo2'"):
        make_policy("ppo2", env)
    plain = gym.make("RoomClassifyActive-v0", **SMALL)
    plain.reset(seed=0)
    with pytest.raises(ValueError, match="wrap the env in RoomBelief"):
        make_policy("answer-now", plain).act(plain.reset(seed=0)[0])
    plain.close()


def test_greedy_looks_around_then_walks_toward_the_deepest_heading(belief_agent):
    env = make_env(belief_agent, max_steps=20, obs_keys=("visible_objects", "seen_objects", "steps", "depth"))
    policy = make_policy("greedy", env, confident=1.1)   # never confident: the whole plan runs
    obs, _ = env.reset(seed=0)
    policy.reset()
    actions, depths, done = [], [], False
    while not done:
        action = policy.act(obs)
        if len(actions) < 12:
            depths.append(policy.ahead(obs))
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert actions[:12] == [1] * 12                                 # a full turn first, remembering depths
    best = int(np.argmax(depths))
    turns = best if best <= 6 else best - 12
    rest = actions[12:-1]
    expected_turns = [1] * turns if turns >= 0 else [2] * -turns
    assert rest[:len(expected_turns)] == expected_turns             # then face the deepest heading
    assert set(rest[len(expected_turns):]) <= {0} and len(rest) - len(expected_turns) <= 4   # walk forward
    assert actions[-1] >= env.unwrapped.n_moves and len(actions) <= 20
    confident = make_policy("greedy", env, confident=0.0)           # confident at once: answers now
    obs, _ = env.reset(seed=0)
    assert confident.act(obs) >= env.unwrapped.n_moves
    with pytest.raises(ValueError, match="greedy reads 'depth'"):
        make_policy("greedy", make_env(belief_agent))
    env.close()


class _FakeActiveEnv:
    """Just what a policy reads of RoomClassifyActive-v0: 3 moves, 30-degree turns, 20 steps, depth."""

    def __init__(self):
        from gymnasium import spaces

        self.n_moves, self.turn, self.max_steps = 3, np.pi / 6, 20
        self.observation_space = spaces.Dict({"depth": spaces.Box(0, 100, (9, 9), np.float32)})
        self.unwrapped = self


def view(middle: float, sides: float = 0.5) -> dict:
    """A 9 x 9 depth image whose middle 3 x 3 block is ``middle`` metres away and the rest ``sides``."""
    depth = np.full((9, 9), sides, np.float32)
    depth[3:6, 3:6] = middle
    return {"depth": depth, "belief": np.log(np.full(23, 1 / 23))}


def test_greedy_measures_the_way_ahead_by_the_views_middle_and_turns_the_short_way_to_the_deepest():
    from agents.policies import GreedyPolicy

    assert GreedyPolicy.ahead(view(4.0)) == 4.0                 # the middle third, not the shallow sides
    assert GreedyPolicy.ahead(view(0.8, sides=9.0)) == pytest.approx(0.8)
    policy = GreedyPolicy(_FakeActiveEnv(), confident=1.1, walk=2, clear=1.0)
    depths = [2.0] * 12
    depths[9] = 6.0                                             # 9 left turns = 3 right turns from the start
    actions = [policy.act(view(d)) for d in depths]
    assert actions == [1] * 12                                   # a full turn to the left, looking
    actions = [policy.act(view(6.0)) for _ in range(3)]
    assert actions == [2, 2, 2]                                  # the short way round to heading 9
    assert [policy.act(view(6.0)), policy.act(view(6.0))] == [0, 0]   # walks while the way is clear, twice
    assert policy.act(view(6.0)) >= 3                            # then answers
    policy.reset()
    depths[9], depths[2] = 2.0, 6.0                              # deepest 2 left turns away: turn left
    [policy.act(view(d)) for d in depths]
    assert [policy.act(view(6.0)) for _ in range(2)] == [1, 1]
    assert policy.act(view(0.5)) >= 3                            # blocked ahead: answers at once


def test_answer_from_belief_and_policy_features(belief_agent):
    env = PolicyFeatures(AnswerFromBelief(make_env(belief_agent, obs_keys=("visible_objects", "seen_objects",
                                                                           "steps", "depth"))))
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    assert env.action_space.n == env.unwrapped.n_moves + 1
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"belief", "confidence", "seen", "steps", "depth", "novelty", "motion"}
    assert obs["novelty"].tolist() == [0.0, 0.0] and obs["motion"].tolist() == [0.0, 0.0, 0.0, 0.0]
    # motion: the last move one-hot (forward, left, right), the net turn in full turns (left positive)
    for action, expected in [(2, [0, 0, 1, -1 / 12]), (2, [0, 0, 1, -2 / 12]), (1, [0, 1, 0, -1 / 12]),
                             (0, [1, 0, 0, -1 / 12])]:
        np.testing.assert_allclose(env.step(action)[0]["motion"], expected, atol=1e-6)
    obs, _ = env.reset(seed=0)
    assert obs["motion"].tolist() == [0.0, 0.0, 0.0, 0.0]               # starts over with the episode
    # novelty: labels first seen at a step / 5, steps since a step last showed one / 12
    seen, since = int(np.count_nonzero(env.unwrapped._copy_obs()["seen_objects"])), 0
    for _ in range(12):
        obs, *_ = env.step(1)
        now = int(np.count_nonzero(env.unwrapped._copy_obs()["seen_objects"]))
        since = 0 if now > seen else since + 1
        np.testing.assert_allclose(obs["novelty"], [min(1, (now - seen) / 5), min(1, since / 12)], atol=1e-6)
        seen = now
    assert env.reset(seed=1)[0]["novelty"].tolist() == [0.0, 0.0]       # starts over with the episode
    assert obs["belief"].sum() == pytest.approx(1.0, abs=1e-5) and obs["confidence"][0] == obs["belief"].max()
    inner = env.env   # AnswerFromBelief
    inner.reset(seed=0)
    expected = env.unwrapped.n_moves + int(np.argmax(inner._belief))
    assert inner.action(env.unwrapped.n_moves) == expected            # "answer" answers the belief's argmax
    with pytest.raises(ValueError, match="invalid action"):
        inner.action(env.unwrapped.n_moves + 1)
    env.close()


def test_mirrored_episodes_mirror_the_policys_inputs_and_turns(belief_agent):
    from agents.ppo import MirrorEpisodes
    def features_env():
        keys = ("visible_objects", "seen_objects", "steps", "depth")
        return PolicyFeatures(AnswerFromBelief(make_env(belief_agent, obs_keys=keys)))

    plain, mirror = features_env(), MirrorEpisodes(features_env())
    flags = [mirror.reset(seed=s)[1]["mirrored"] for s in range(12)]
    assert flags == [mirror.reset(seed=s)[1]["mirrored"] for s in range(12)]     # drawn from the reset seed
    assert 0 < sum(flags) < 12
    seed = flags.index(True)
    seen, _ = mirror.reset(seed=seed)
    obs, _ = plain.reset(seed=seed)
    for mirrored_action, action in [(1, 2), (1, 2), (2, 1), (0, 0)]:
        np.testing.assert_array_equal(seen["depth"], obs["depth"][::-1])
        np.testing.assert_array_equal(seen["motion"], obs["motion"][[0, 2, 1, 3]] * [1, 1, 1, -1])
        for key in ("belief", "confidence", "seen", "steps", "novelty"):
            np.testing.assert_array_equal(seen[key], obs[key])
        seen, *_ = mirror.step(mirrored_action)   # "left" in the mirror is a right turn in the room
        obs, *_ = plain.step(action)
    assert not np.array_equal(obs["depth"], obs["depth"][::-1])
    unmirrored = flags.index(False)
    np.testing.assert_array_equal(mirror.reset(seed=unmirrored)[0]["depth"], plain.reset(seed=unmirrored)[0]["depth"])
    with pytest.raises(ValueError, match="MirrorEpisodes wraps PolicyFeatures"):
        MirrorEpisodes(make_env(belief_agent))
    plain.close(), mirror.close()


def test_a_deeper_left_model_acts_in_evaluation_as_in_training(belief_agent, tmp_path):
    from agents.ppo import MirrorEpisodes, train_ppo
    with pytest.raises(ValueError, match="mirror mode must be one of random, deeper-left, got 'sideways'"):
        train_ppo(belief_agent, tmp_path / "bad", timesteps=256, n_envs=1, split="test", mirror="sideways")
    assert not (tmp_path / "bad").exists()
    train_ppo(belief_agent, tmp_path / "ppo", timesteps=256, n_envs=1, seed=0, split="test", progress=False,
              checkpoints=1, resolution=32, rollout_steps=256, mirror="deeper-left")
    path = str(tmp_path / "ppo" / "model.zip")
    keys = ("visible_objects", "seen_objects", "steps", "depth")
    env = make_env(belief_agent, obs_keys=keys)
    policy = make_policy(path, env)
    assert policy.frame is not None and policy.frame.mode == "deeper-left"
    training = MirrorEpisodes(PolicyFeatures(AnswerFromBelief(make_env(belief_agent, obs_keys=keys))),
                              mode="deeper-left")
    mirrored = set()
    for seed in range(6):   # the same env actions, the model acting on the training wrapper's frame
        features, info = training.reset(seed=seed)
        mirrored.add(info["mirrored"])
        obs, _ = env.reset(seed=seed)
        policy.reset()
        done, first = False, True
        while not done:
            expected, _ = policy.model.predict(features, episode_start=np.array([first]), deterministic=True)
            first = False
            action = policy.act(obs)
            in_env = training.frame.action(expected)
            assert action == (in_env if in_env < env.unwrapped.n_moves else env.unwrapped.n_moves
                              + int(np.argmax(obs["belief"])))
            features, _, terminated, truncated, _ = training.step(expected)
            obs, _, done_env, cut, _ = env.step(action)
            done = terminated or truncated
            assert done == (done_env or cut)
    assert mirrored == {True, False}
    policy.model.roomenv_mirror = "sideways"
    policy.model.save(tmp_path / "odd.zip")
    with pytest.raises(ValueError, match="trained in mirror mode 'sideways', which this roomenv does not know"):
        make_policy(str(tmp_path / "odd.zip"), env)
    env.close(), training.close()


def test_short_ppo_run_saves_loads_and_acts_deterministically(belief_agent, tmp_path, monkeypatch):
    from agents.ppo import ppo_settings, train_ppo

    # every update reads the same number of env steps, split over the envs
    assert [ppo_settings(n)["n_steps"] for n in (1, 2, 8)] == [1024, 512, 128]
    scratch = tmp_path / "tmp"   # the temp dir, where SB3's default logger would leave an empty folder
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    summary = train_ppo(belief_agent, tmp_path / "ppo", timesteps=256, n_envs=1, seed=0, split="test",
                        progress=False, checkpoints=1, resolution=32, rollout_steps=256)
    assert not list(scratch.glob("SB3-*"))
    assert (tmp_path / "ppo" / "model.zip").is_file() and (tmp_path / "ppo" / "training.json").is_file()
    assert summary["curve"] and summary["curve"][-1]["timesteps"] >= 1 and summary["ppo"]["n_steps"] == 256
    assert summary["ppo"]["learning_rate"] == 3e-4 and summary["ppo"]["clip_range"] == 0.2   # constant
    assert summary["mirror"] == "deeper-left"   # the default frame
    assert json.loads((tmp_path / "ppo" / "training.json").read_text())["timesteps"] == 256
    env = make_env(belief_agent, obs_keys=("visible_objects", "seen_objects", "steps", "depth"))
    first = [run(env, make_policy(str(tmp_path / "ppo" / "model.zip"), env), seed=s)[0] for s in (0, 1)]
    again = [run(env, make_policy(str(tmp_path / "ppo" / "model.zip"), env), seed=s)[0] for s in (0, 1)]
    assert first == again and all(a[-1] >= env.unwrapped.n_moves or len(a) == 20 for a in first)
    other = make_env(belief_agent, obs_keys=("visible_objects", "seen_objects", "depth"), resolution=48, max_steps=9)
    with pytest.warns(UserWarning, match=r"trained with resolution=\(32, 32\), max_steps=20 \(its training.json\) "
                                         r"but acts in an env with resolution=\(48, 48\), max_steps=9"):
        make_policy(str(tmp_path / "ppo" / "model.zip"), other)
    other.close()
    # a model acting on another belief than the one it learned on (the CLI writes it into training.json)
    training = json.loads((tmp_path / "ppo" / "training.json").read_text())
    (tmp_path / "ppo" / "training.json").write_text(json.dumps({**training, "belief": {"agent": "logreg-nearby"}}))
    with pytest.warns(UserWarning, match=r"trained with belief=logreg-nearby \(its training.json\) but acts in an "
                                         r"env with belief=logreg$"):
        make_policy(str(tmp_path / "ppo" / "model.zip"), env)
    (tmp_path / "ppo" / "training.json").write_text(json.dumps({**training, "belief": {"agent": "logreg", "data": "rooms"}}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_policy(str(tmp_path / "ppo" / "model.zip"), env)
    with pytest.raises(Exception, match="not a stable-baselines3 PPO model"):
        (tmp_path / "bad.zip").write_bytes(b"not a zip")
        make_policy(str(tmp_path / "bad.zip"), env)
    env.close()
    # roomenv policy eval reads the zip once, both to see what the model reads and to act with it
    import agents.ppo
    from eval.cli import main

    import eval.policy_eval

    loads, load = [], agents.ppo.load_model
    for module in (agents.ppo, eval.policy_eval):
        monkeypatch.setattr(module, "load_model", lambda path: loads.append(path) or load(path))
    model = str(tmp_path / "ppo" / "model.zip")
    (tmp_path / "ppo" / "training.json").write_text(json.dumps(training))   # train_ppo's record: no belief named
    belief_agent.save(tmp_path / "rooms.agent")
    assert main(["policy", "eval", "--policy", model, "--split", "test", "--starts", "1", "--rooms", "10",
                 "--belief-file", str(tmp_path / "rooms.agent"), "--out", str(tmp_path / "eval"), "--quiet"]) == 0
    assert loads == [model]
    row = json.loads((tmp_path / "eval" / "results.json").read_text())["policies"][model]
    assert row["n_episodes"] == 10 and 1 <= row["mean_steps"] <= 20


def test_answer_thresholds_replay_what_the_model_does_with_them(belief_agent, tmp_path, capsys):
    """One never-answering pass gives, for every threshold, the very episodes the model plays when it
    answers at that threshold (and its own rule's): same rightness and steps, episode by episode."""
    from agents.ppo import PPOPolicy
    from agents.ppo import train_ppo
    from eval.answer_thresholds import answer_probability_episodes, answered, choose_threshold, point
    from eval.policy_eval import episode_plan, evaluate_policy

    train_ppo(belief_agent, tmp_path / "ppo", timesteps=256, n_envs=1, seed=0, split="test", progress=False,
              checkpoints=1, resolution=32, rollout_steps=256, max_steps=8)
    model = str(tmp_path / "ppo" / "model.zip")
    env = make_env(belief_agent, obs_keys=("visible_objects", "seen_objects", "steps", "depth"), max_steps=8)
    plan = episode_plan(env, starts=2, seed=3, rooms=6)
    episodes = answer_probability_episodes(env, model, plan, progress=False)
    assert all(len(e["answer_probability"]) == len(e["belief_correct"]) == 8 for e in episodes)
    probabilities = sorted(p for e in episodes for p in e["answer_probability"])
    assert probabilities[0] < probabilities[-1]   # the model's answer probability changes over the steps
    middle = probabilities[len(probabilities) // 2]
    for threshold in (None, probabilities[0], middle, probabilities[-1] + 1e-6):
        played = evaluate_policy(env, PPOPolicy(env, model, answer_threshold=threshold), plan, progress=False)
        assert [answered(e, threshold) for e in episodes] == [(e["correct"], e["steps"]) for e in played["episodes"]]
        assert point(episodes, threshold) == {"threshold": threshold, "accuracy": played["accuracy"],
                                              "mean_steps": played["mean_steps"]}
    assert point(episodes, probabilities[0])["mean_steps"] == 1.0   # every episode answers at once
    assert point(episodes, probabilities[-1] + 1e-6) == {"threshold": probabilities[-1] + 1e-6, "accuracy": 0.0,
                                                         "mean_steps": 8.0}   # none answers: cut off, wrong
    with pytest.raises(ConfigError, match="answer_threshold must be a positive number, got 0"):
        PPOPolicy(env, model, answer_threshold=0)
    env.close()
    curve = [{"threshold": 0.1, "accuracy": 0.5, "mean_steps": 2.0}, {"threshold": 0.2, "accuracy": 0.7, "mean_steps": 4.0},
             {"threshold": 0.3, "accuracy": 0.7, "mean_steps": 3.5}, {"threshold": 0.4, "accuracy": 0.9, "mean_steps": 7.0}]
    assert choose_threshold(curve, 6.5) == 0.3 and choose_threshold(curve, 7) == 0.4
    assert choose_threshold(curve, 1.5) is None
    # the CLI: the sweep, then eval at its chosen threshold gives the sweep's point for it
    from eval.cli import main

    belief_agent.save(tmp_path / "rooms.agent")
    common = ["--policy", model, "--split", "test", "--rooms", "3", "--starts", "1", "--belief-file",
              str(tmp_path / "rooms.agent"), "--resolution", "32", "--max-steps", "8", "--quiet"]
    assert main(["policy", "thresholds", *common, "--max-mean-steps", "5", "--out", str(tmp_path / "t")]) == 0
    swept = json.loads((tmp_path / "t" / "thresholds.json").read_text())
    assert [row["threshold"] for row in swept["curve"]] == [round(0.05 * k, 2) for k in range(1, 20)]
    assert swept["chosen"] == choose_threshold(swept["curve"], 5) and (tmp_path / "t" / "thresholds.png").is_file()
    assert "| answering is most probable (the model's own rule) |" in capsys.readouterr().out
    chosen = swept["chosen"] or 0.5
    assert main(["policy", "eval", *common, "--answer-threshold", str(chosen), "--out", str(tmp_path / "e")]) == 0
    evaluated = json.loads((tmp_path / "e" / "results.json").read_text())
    assert evaluated["config"]["answer_threshold"] == chosen
    row = evaluated["policies"][model]
    assert {"accuracy": row["accuracy"], "mean_steps": row["mean_steps"]} == \
        {k: v for k, v in point(swept["episodes"], chosen).items() if k != "threshold"}
    for flags, said in ((["--answer-threshold", "0"], "--answer-threshold must be within (0, 1], got 0.0"),
                        (["--answer-threshold", "1.5"], "--answer-threshold must be within (0, 1], got 1.5")):
        assert main(["policy", "eval", *common, *flags, "--out", str(tmp_path / "no")]) == 1
        assert said in capsys.readouterr().err
    assert main(["policy", "eval", "--policy", "rotate", "--answer-threshold", "0.5", "--out", str(tmp_path / "no"),
                 "--quiet"]) == 1
    assert "--policy names no model's .zip" in capsys.readouterr().err
    assert main(["policy", "thresholds", "--policy", "rotate", "--out", str(tmp_path / "no"), "--quiet"]) == 1
    assert "--policy must be one PPO model's .zip, got 'rotate'" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_short_recurrent_ppo_run_carries_its_lstm_state_within_an_episode_only(belief_agent, tmp_path, capsys,
                                                                                few_rooms):
    from agents.ppo import train_ppo

    summary = train_ppo(belief_agent, tmp_path / "lstm", timesteps=256, n_envs=1, seed=0, split="test",
                        progress=False, checkpoints=1, algo="recurrent-ppo", rgb_size=36, resolution=32,
                        rollout_steps=256)
    assert summary["algo"] == "recurrent-ppo" and summary["policy_kwargs"] == {"lstm_hidden_size": 64}
    assert summary["rgb_size"] == 36
    with pytest.raises(Exception, match="unknown algorithm 'a2c'; available: ppo, recurrent-ppo"):
        train_ppo(belief_agent, tmp_path / "a2c", timesteps=8, n_envs=1, algo="a2c")
    assert not (tmp_path / "a2c").exists()   # refused before anything is written

    model = str(tmp_path / "lstm" / "model.zip")
    with pytest.raises(ValueError, match=r"reads \['rgb'\]: add them to the env's obs_keys"):
        make_policy(model, make_env(belief_agent, obs_keys=("visible_objects", "seen_objects", "steps", "depth")))
    env = make_env(belief_agent, obs_keys=("visible_objects", "seen_objects", "steps", "depth", "rgb"))
    policy = make_policy(model, env)
    assert type(policy.model).__name__ == "RecurrentPPO" and policy.space["rgb"].shape == (3, 36, 36)  # SB3: channels first
    fresh = run(env, policy, seed=0)[0]
    assert policy.state is not None and policy.state[0].shape == (1, 1, 64)   # (layers, envs, units)
    run(env, policy, seed=1)
    assert run(env, policy, seed=0)[0] == fresh   # reset() starts the LSTM afresh
    assert run(env, make_policy(model, env), seed=0)[0] == fresh
    policy.reset()
    assert policy.state is None and policy.episode_start.tolist() == [True]
    # answer thresholds read a PPO model's action probabilities: refused for an LSTM's, before any work
    with pytest.raises(ConfigError, match="answer_threshold reads a PPO model's action probabilities; .* is a "
                                          "RecurrentPPO model"):
        make_policy(model, env, answer_threshold=0.5)
    env.close()
    from eval.cli import main

    assert main(["policy", "thresholds", "--policy", model, "--out", str(tmp_path / "no"), "--quiet"]) == 1
    assert f"--policy {model} is a RecurrentPPO model: answer thresholds read a PPO model's action probabilities" \
        in capsys.readouterr().err
    assert not (tmp_path / "no").exists()
    # choosing a checkpoint of a run that reads the view renders the view (--rgb-size with --select-on val)
    from eval.policy_eval import select_checkpoint

    selection = select_checkpoint(tmp_path / "lstm", belief_agent, "test", starts=1, progress=False, resolution=32)
    assert selection["chosen"] in [c["model"] for c in selection["candidates"]] and len(selection["candidates"]) == 2


def test_policy_eval_cli_is_reproducible_from_a_seed(belief_file, tmp_path, capsys, monkeypatch):
    import eval.policy_belief as policy_belief
    import eval.policy_eval as policy_eval
    from eval.cli import main

    args = ["policy", "eval", "--policy", "answer-now,rotate,greedy", "--split", "test", "--starts", "2",
            "--rooms", "12", "--belief-file", str(belief_file), "--resolution", "64", "--visible-range", "4", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    a = json.loads((tmp_path / "a" / "results.json").read_text())
    b = json.loads((tmp_path / "b" / "results.json").read_text())
    assert a == b
    assert a["config"]["belief_file"] == str(belief_file) and "belief" not in a["config"]
    assert a["environment"]["packages"]["stable-baselines3"] and a["environment"]["packages"]["torch"]
    assert a["config"]["resolution"] == 64 and a["config"]["max_steps"] == 20 and a["config"]["visible_range"] == 4
    rows = a["policies"]
    assert set(rows) == {"answer-now", "rotate", "greedy"}
    assert rows["answer-now"]["mean_steps"] == 1.0 and rows["rotate"]["mean_steps"] == 13.0
    assert a["config"]["n_rooms"] == 12
    for row in rows.values():
        assert set(row) >= {"accuracy", "mean_steps", "mean_return", "n_episodes", "episodes"}
        assert row["n_episodes"] == 24   # the first 12 rooms, from 2 start poses each
        assert [e["seed"] for e in row["episodes"]] == [0] * 12 + [1] * 12
    assert [e["room_id"] for e in rows["rotate"]["episodes"]] == [e["room_id"] for e in rows["greedy"]["episodes"]]
    # every policy but the first is compared with the first on the same episodes
    assert "paired" not in rows["answer-now"]
    for name in ("rotate", "greedy"):
        pairs = list(zip(rows[name]["episodes"], rows["answer-now"]["episodes"]))
        assert rows[name]["paired"]["reference"] == "answer-now"
        assert rows[name]["paired"]["right_alone"] == sum(a["correct"] and not b["correct"] for a, b in pairs)
        assert rows[name]["paired"]["difference"] == pytest.approx(rows[name]["accuracy"] - rows["answer-now"]["accuracy"])
    assert "| policy | room acc. | mean steps | mean return | episodes | vs answer-now |" in (tmp_path / "a" / "results.md").read_text()
    with open(tmp_path / "a" / "results.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert [r["policy"] for r in table] == ["answer-now", "rotate", "greedy"]
    assert [float(r["accuracy"]) for r in table] == [rows[r["policy"]]["accuracy"] for r in table]
    assert [int(r["n_episodes"]) for r in table] == [24] * 3 and float(table[1]["mean_steps"]) == 13.0
    assert table[0]["paired_difference"] == "" and int(table[2]["paired_right_alone"]) == rows["greedy"]["paired"]["right_alone"]
    # two runs pooled: the same accuracies over twice the episodes
    capsys.readouterr()
    assert main(["policy", "compare", str(tmp_path / "a" / "results.json"), str(tmp_path / "b" / "results.json"),
                 "--reference", "rotate", "--format", "json"]) == 0
    pooled = json.loads(capsys.readouterr().out)["policies"]
    assert list(pooled) == ["rotate", "answer-now", "greedy"] and pooled["greedy"]["n_episodes"] == 48
    assert pooled["greedy"]["accuracy"] == pytest.approx(rows["greedy"]["accuracy"])
    greedy_alone = sum(a["correct"] and not b["correct"] for a, b in zip(rows["greedy"]["episodes"], rows["rotate"]["episodes"]))
    assert pooled["greedy"]["paired"]["reference"] == "rotate" and pooled["greedy"]["paired"]["right_alone"] == 2 * greedy_alone
    assert (tmp_path / "a" / "accuracy_vs_steps.png").is_file() and (tmp_path / "a" / "trajectories.png").is_file()
    with monkeypatch.context() as patch:   # a bad name fails at once, before the belief's views are rendered
        patch.setattr(policy_belief, "fit_belief_agent", lambda *a, **k: pytest.fail("belief trained before the check"))
        assert main(["policy", "eval", "--policy", "rotate,spin", "--out", str(tmp_path / "c"), "--quiet"]) == 1
    assert "unknown policy 'spin'" in capsys.readouterr().err and not (tmp_path / "c").exists()
    assert main(["policy", "eval", "--policy", "rotate", "--belief", "logreg", "--belief-options", '{"Cee": 1}',
                 "--out", str(tmp_path / "d"), "--quiet"]) == 1
    assert "agent 'logreg' has no option(s) ['Cee']" in capsys.readouterr().err
    assert main(["policy", "eval", "--policy", "rotate", "--belief-options", '{"Cee": 1}',
                 "--out", str(tmp_path / "d"), "--quiet"]) == 1   # the default belief's options and these
    assert "agent 'fused' has no option(s) ['Cee']" in capsys.readouterr().err
    with monkeypatch.context() as patch:   # an unknown belief fails before the houses are loaded
        patch.setattr(policy_eval.gym, "make", lambda *a, **k: pytest.fail("houses loaded before the check"))
        assert main(["policy", "eval", "--policy", "rotate", "--belief", "oracle", "--out", str(tmp_path / "g"),
                     "--quiet"]) == 1
        assert "unknown agent 'oracle'" in capsys.readouterr().err
        assert main(["policy", "eval", "--policy", "rotate", "--belief", "logreg", "--belief-options", '{"C": 0}',
                     "--out", str(tmp_path / "h"), "--quiet"]) == 1
        assert "agent 'logreg' option 'C' must be positive" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:
        main(["policy", "eval", "--policy", "rotate", "--belief-options", "[1]", "--out", str(tmp_path / "e")])
    assert usage.value.code == 2 and "--belief-options: must be a JSON object, got [1]" in capsys.readouterr().err
    assert main(["policy", "eval", "--policy", "rotate", "--rooms", "0", "--out", str(tmp_path / "f"), "--quiet"]) == 1
    assert "--rooms must be at least 1, got 0" in capsys.readouterr().err


def test_policy_train_cli_with_two_processes(belief_file, tmp_path, capsys, few_rooms):
    from eval.cli import main
    from eval.policy_eval import fit_belief_agent

    out = tmp_path / "run"
    assert main(["policy", "train", "--algo", "ppo", "--timesteps", "128", "--n-envs", "2", "--select-on", "val",
                 "--belief-file", str(belief_file), "--resolution", "32", "--max-steps", "8", "--out", str(out),
                 "--quiet"]) == 0
    assert (out / "model.zip").is_file() and (out / "training.png").is_file()
    printed = capsys.readouterr().out
    # PPO trains whole rollouts (1,024 env steps): what was trained is said and recorded, not the 128 asked
    assert "trained PPO for 1,024 steps (PPO trains whole rollouts; asked for 128)" in printed
    # the model is chosen on the validation rooms among the checkpoints and the final model
    training = json.loads((out / "training.json").read_text())
    assert (training["timesteps"], training["timesteps_requested"]) == (1024, 128)
    saved = out / "belief.agent"
    assert training["belief"] == {"loaded_from": str(belief_file), "file": "belief.agent",
                                  "sha256": hashlib.sha256(saved.read_bytes()).hexdigest()}
    assert saved.read_bytes() == belief_file.read_bytes()   # the very bytes given
    assert training["env"] == {"step_cost": 0.005, "resolution": 32, "max_steps": 8}   # the default step cost
    assert training["mirror"] == "deeper-left" and training["n_envs"] == 2
    selection = training["selection"]
    names = [c["model"] for c in selection["candidates"]]
    assert selection["split"] == "val" and names[-1] == "final_model.zip" and selection["chosen"] in names
    assert selection["env"] == {"resolution": 32, "max_steps": 8}
    assert all(c["mean_steps"] <= 8 for c in selection["candidates"])
    best = max(selection["candidates"], key=lambda c: (round(c["mean_return"], 6), -c["mean_steps"]))
    assert selection["chosen"] == best["model"]
    assert (out / selection["chosen"]).read_bytes() == (out / "model.zip").read_bytes()
    assert f"model.zip = {selection['chosen']} (best mean return on the val rooms" in printed
    # with no flag, eval uses the run's own belief (checked by its SHA-256) and its env settings
    model, quick = str(out / "model.zip"), ["--rooms", "1", "--starts", "1"]
    assert main(["policy", "eval", "--policy", f"rotate,{model}", *quick, "--out", str(tmp_path / "e1"),
                 "--quiet"]) == 0
    own = json.loads((tmp_path / "e1" / "results.json").read_text())
    assert own["config"]["belief_file"] == str(saved.resolve()) and own["config"]["belief_sha256"] == \
        training["belief"]["sha256"]
    assert (own["config"]["resolution"], own["config"]["max_steps"]) == (32, 8)
    assert own["policies"][model]["n_episodes"] == 1
    # the same belief given as a file: the same episodes
    assert main(["policy", "eval", "--policy", f"rotate,{model}", "--belief-file", str(saved), *quick,
                 "--out", str(tmp_path / "e5"), "--quiet"]) == 0
    from_file = json.loads((tmp_path / "e5" / "results.json").read_text())
    assert from_file["policies"] == own["policies"]
    assert f"belief from `{saved}`" in capsys.readouterr().out
    # a belief the flags ask for is refused for a model trained with a saved one, unless asked for
    assert main(["policy", "eval", "--policy", model, "--belief", "logreg", *quick, "--out", str(tmp_path / "e2"),
                 "--quiet"]) == 1
    assert f"--policy {model} was trained with a belief read from a file ({out / 'training.json'}): evaluate it " \
        "without belief flags (its run's own), or pass --any-belief" in capsys.readouterr().err
    assert not (tmp_path / "e2").exists()
    other = tmp_path / "other.agent"
    fit_belief_agent("logreg", data="rooms", progress=False, C=0.5).save(other)
    assert main(["policy", "eval", "--policy", model, "--belief-file", str(other), *quick,
                 "--out", str(tmp_path / "e6"), "--quiet"]) == 1
    assert f"--belief-file {other} is not the belief --policy {model} was trained with" in capsys.readouterr().err
    assert main(["policy", "eval", "--policy", model, "--belief-file", str(other), "--any-belief", *quick,
                 "--out", str(tmp_path / "e3"), "--quiet"]) == 0
    for flags, said in ((["--belief-file", str(saved), "--belief", "logreg", "--belief-options", '{"C": 1}'],
                         f"--belief-file {saved} is a belief already trained; --belief, --belief-options say "
                         "how to train one: drop them"),
                        (["--belief-file", str(tmp_path / "none.agent")], f"agent file not found: {tmp_path}"),
                        (["--belief-file", str(out / "training.json")], "not an agent file written by Agent.save")):
        assert main(["policy", "eval", "--policy", "rotate", *flags, *quick, "--out", str(tmp_path / "e6"),
                     "--quiet"]) == 1
        assert said in capsys.readouterr().err
    assert not (tmp_path / "e6").exists()
    # the run's belief file changed after training: named, not used
    saved.write_bytes(other.read_bytes())
    assert main(["policy", "eval", "--policy", model, *quick, "--out", str(tmp_path / "e7"), "--quiet"]) == 1
    assert f"{saved} is not the belief {out / 'training.json'} records" in capsys.readouterr().err
    saved.write_bytes(belief_file.read_bytes())
    # a training.json that cannot be read is named, not taken for one without a belief
    written = (out / "training.json").read_text()
    (out / "training.json").write_text(written[:50])
    assert main(["policy", "eval", "--policy", model, *quick, "--out", str(tmp_path / "e4"), "--quiet"]) == 1
    assert f"{out / 'training.json'} cannot be read (" in capsys.readouterr().err
    # ... nor is one that parses but is no run's record, or names its belief without its agent (before:
    # evaluated with the default belief, without a word)
    for bad, said in ((["a list"], "is not a record roomenv policy train wrote (a JSON object with 'algo' and 'env')"),
                      ({"env": {}}, "is not a record roomenv policy train wrote"),
                      ({**json.loads(written), "belief": "fused"}, 'names its belief without the agent and its data '
                                                                   '(got "fused")')):
        (out / "training.json").write_text(json.dumps(bad))
        assert main(["policy", "eval", "--policy", model, *quick, "--out", str(tmp_path / "e4"), "--quiet"]) == 1
        assert said in capsys.readouterr().err
    (out / "training.json").write_text(json.dumps({k: v for k, v in json.loads(written).items() if k != "belief"}))
    assert main(["policy", "eval", "--policy", model, "--belief-file", str(other), *quick,
                 "--out", str(tmp_path / "e4"), "--quiet"]) == 0   # a record naming no belief: not checked
    (out / "training.json").write_text(written)
    assert main(["policy", "train", "--timesteps", "0", "--out", str(tmp_path / "t"), "--quiet"]) == 1
    assert "--timesteps and --n-envs must be positive" in capsys.readouterr().err
    assert main(["policy", "train", "--n-envs", "3", "--out", str(tmp_path / "t"), "--quiet"]) == 1
    assert "n_envs must divide the rollout's 1024 steps into parts of 2 or more steps, got 3" in capsys.readouterr().err
    assert main(["policy", "train", "--out", str(out), "--quiet"]) == 1
    assert f"--out {out} already holds files" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()   # refused before the belief is trained or the folder made
    for removed in (["--split", "test"], ["--lr-decay", "linear"], ["--belief-folds", "4"], ["--no-depth"],
                    ["--rgb-size", "36"], ["--belief-data", "rooms"], ["--mirror", "random"]):
        with pytest.raises(SystemExit):   # switches that served one experiment are gone
            main(["policy", "train", *removed, "--out", str(tmp_path / "t")])
    capsys.readouterr()
    assert main(["policy", "eval", "--policy", "rotate", "--max-steps", "0", "--out", str(out), "--quiet"]) == 1
    assert "--max-steps must be within 1..1000, got 0" in capsys.readouterr().err
    assert main(["policy", "eval", "--policy", "rotate", "--visible-range", "0", "--out", str(out), "--quiet"]) == 1
    assert "--visible-range must be within 0.1..1000 metres, got 0.0" in capsys.readouterr().err


def test_policy_train_in_other_houses(belief_file, tmp_path, capsys, monkeypatch):
    """--train-houses DIR: PPO's training envs are built from DIR's houses, not the built-in split,
    while the belief stays trained on the built-in train split; bad uses fail before any work."""
    import agents.ppo
    import eval.policy_cli
    from eval.cli import main

    houses = tmp_path / "houses"
    assert main(["houses", "generate", "--seed", "1000", "--count", "2", "--out", str(houses)]) == 0
    built = {}

    def train(belief, run, timesteps, n_envs, seed, split, progress, algo, mirror, **env_kwargs):
        env = agents.ppo.training_env(split, belief, seed, mirror=mirror, **env_kwargs)
        built["scenes"] = {record.scene_id for record in env.unwrapped.records}
        obs, info = env.reset(seed=0)
        built["scene"] = info["scene_id"]
        env.close()
        run.write_record({"algo": algo, "curve": [], "env": env_kwargs})

    monkeypatch.setattr(eval.policy_cli, "train_ppo", train)
    out = tmp_path / "run"
    assert main(["policy", "train", "--train-houses", str(houses), "--belief-file", str(belief_file),
                 "--resolution", "32", "--out", str(out), "--quiet"]) == 0
    assert built["scenes"] == {"procedural_001000", "procedural_001001"} and built["scene"] in built["scenes"]
    assert json.loads((out / "training.json").read_text())["env"]["data_path"] == str(houses.resolve())
    capsys.readouterr()
    assert main(["policy", "train", "--train-houses", str(tmp_path / "none"), "--out", str(tmp_path / "no"),
                 "--quiet"]) == 1
    assert f"dataset directory not found: {tmp_path / 'none'}" in capsys.readouterr().err
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "procedural_001000").symlink_to(houses / "procedural_001000", target_is_directory=True)
    (broken / "procedural_001009").mkdir()
    (broken / "procedural_001009" / "procedural_001009.house").write_text("ASCII 1.0\nH nonsense\n")
    assert main(["policy", "train", "--train-houses", str(broken), "--out", str(tmp_path / "no"), "--quiet"]) == 1
    assert "procedural_001009.house" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()   # named before the belief is fitted or the folder made
    (houses / "procedural_000033").mkdir()
    (houses / "procedural_000033" / "procedural_000033.house").write_text("")
    assert main(["policy", "train", "--train-houses", str(houses), "--out", str(tmp_path / "no"), "--quiet"]) == 1
    assert "holds built-in val or test houses (procedural_000033)" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_belief_trained_on_other_houses_too(tmp_path, capsys, monkeypatch, few_rooms):
    """--belief-houses DIR: the belief's training examples are the train split's and every room of
    DIR's houses (partial views or whole rooms); the run records the houses, policy eval refuses the
    model with a belief trained without them, and bad uses fail before any work."""
    import eval.policy_belief
    import eval.policy_cli
    from eval import policy_eval
    from eval.cli import main

    houses = tmp_path / "houses"
    assert main(["houses", "generate", "--seed", "1000", "--count", "1", "--out", str(houses), "--quiet"]) == 0
    capsys.readouterr()
    test_only = policy_eval.partial_view_examples("test", starts=1, seed=5, progress=False, with_scenes=True,
                                                  resolution=32)
    both = policy_eval.partial_view_examples("test", starts=1, seed=5, progress=False, with_scenes=True,
                                             houses=houses, resolution=32)
    extra = [example for scene, example in both if scene == "procedural_001000"]
    assert [(scene, label) for scene, (_, label) in both[:len(test_only)]] == \
        [(scene, label) for scene, (_, label) in test_only]
    house_rooms = gym.make("RoomClassify-v0", split="all", source="mp3d", data_path=str(houses),
                           obs_keys=("objects",), progress=False)
    assert len(extra) == len(both) - len(test_only) == min(few_rooms, len(house_rooms.unwrapped.records)) * 13
    house_rooms.close()
    views = policy_eval.PartialViews("test", ("depth",), starts=1, seed=5, progress=False, houses=houses,
                                     resolution=32)
    assert len(views) == len(both) and sum(1 for _ in views) == len(both)
    # the train split's rooms from VIEW_STARTS start poses, the many houses' from HOUSE_VIEW_STARTS
    assert len(policy_eval.PartialViews("test", ("depth",), progress=False, houses=houses, resolution=32)) == \
        13 * (policy_eval.VIEW_STARTS * len(test_only) // 13 + policy_eval.HOUSE_VIEW_STARTS * len(extra) // 13)
    alone = policy_eval.fit_belief_agent("logreg", split="test", data="rooms", progress=False)
    with_houses = policy_eval.fit_belief_agent("logreg", split="test", data="rooms", progress=False, houses=houses)
    probe = {"objects": np.asarray(test_only[0][1][0]["objects"], np.float32)}
    assert not np.allclose(alone.scores(probe), with_houses.scores(probe))   # the houses' rooms were learned from

    trained = {}

    def train(belief, run, *args, **kwargs):
        trained["belief"] = belief
        run.model.write_bytes(b"")
        run.write_record({"algo": "ppo", "curve": [], "env": {}})

    monkeypatch.setattr(eval.policy_cli, "train_ppo", train)
    # the belief fitted on whole rooms, for speed (what it is trained on is not what this test is about)
    monkeypatch.setattr(eval.policy_belief, "fit_belief_agent",
                        lambda *args, **kwargs: policy_eval.fit_belief_agent(*args, **{**kwargs, "data": "rooms"}))
    out = tmp_path / "run"
    assert main(["policy", "train", "--belief", "logreg", "--belief-houses", str(houses),
                 "--resolution", "32", "--out", str(out), "--quiet"]) == 0
    record = json.loads((out / "training.json").read_text())["belief"]
    assert record["houses"] == str(houses.resolve())
    # trained again from the belief the run saved: no fit, the same belief, and the very file kept
    fitted = trained.pop("belief")
    again = tmp_path / "again"
    assert main(["policy", "train", "--belief-file", str(out / "belief.agent"), "--resolution", "32",
                 "--out", str(again), "--quiet"]) == 0
    assert type(trained["belief"]) is type(fitted) and trained["belief"] is not fitted
    assert np.array_equal(trained["belief"].scores(probe), fitted.scores(probe))
    assert (again / "belief.agent").read_bytes() == (out / "belief.agent").read_bytes()
    assert json.loads((again / "training.json").read_text())["belief"] == {
        "loaded_from": str(out / "belief.agent"), "file": "belief.agent", "sha256": record["sha256"]}
    capsys.readouterr()
    assert main(["policy", "eval", "--policy", str(again / "model.zip"), "--belief", "logreg",
                 "--out", str(tmp_path / "ev"), "--quiet"]) == 1
    assert f"--policy {again / 'model.zip'} was trained with a belief read from a file ({again / 'training.json'}): " \
           "evaluate it without belief flags (its run's own), or pass --any-belief" in capsys.readouterr().err
    assert main(["policy", "train", "--belief-file", str(out / "belief.agent"), "--belief", "logreg",
                 "--out", str(tmp_path / "no"), "--quiet"]) == 1
    assert "--belief say how to train one: drop them" in capsys.readouterr().err
    assert main(["policy", "eval", "--policy", str(out / "model.zip"), "--belief", "logreg",
                 "--out", str(tmp_path / "ev"), "--quiet"]) == 1
    assert f"and the houses {houses.resolve()} ({out / 'training.json'}), not 'logreg' on views with {{}}: " \
           f"evaluate it with --belief logreg --belief-options '{{}}' --belief-houses {houses.resolve()} or " \
           "without belief flags (its run's own), or pass --any-belief" in capsys.readouterr().err
    for flags, message in [
            (["--belief-houses", str(tmp_path / "none")], f"dataset directory not found: {tmp_path / 'none'}"),
            (["--belief-houses", str(houses), "--train-houses", str(houses)], "give each its own houses")]:
        assert main(["policy", "train", *flags, "--out", str(tmp_path / "no"), "--quiet"]) == 1
        assert message in capsys.readouterr().err
    (houses / "procedural_000024").mkdir()
    (houses / "procedural_000024" / "procedural_000024.house").write_text("")
    assert main(["policy", "eval", "--policy", "rotate", "--belief-houses", str(houses), "--out", str(tmp_path / "no"),
                 "--quiet"]) == 1
    assert "--belief-houses" in (err := capsys.readouterr().err) and "holds built-in val or test houses " \
        "(procedural_000024): a belief trained on them would be evaluated on the rooms it learned from" in err
    assert not (tmp_path / "no").exists()
