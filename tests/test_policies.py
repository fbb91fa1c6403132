"""The belief wrapper and the scripted policies of the active env."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import roomenv  # noqa: F401
from agents.baselines import LogRegAgent
from agents.policies import make_policy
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
