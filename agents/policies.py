"""Policies for ``RoomClassifyActive-v0``: where to look and when to answer. One interface -
``reset()``, ``act(observation) -> action`` - for scripted and learned policies alike. Scripted
policies answer with the argmax of the observation's ``belief`` (see ``roomenv.wrappers.RoomBelief``).

* ``answer-now``: answer from the first view.
* ``rotate``: turn left in place through 360 degrees (12 turns of 30 degrees by default), then answer.
* ``random-walk``: ``budget`` random moves (forward, left, right; seeded), then answer.
* ``greedy`` (oracle-free: it reads only the observation's belief and depth): turn through 360
  degrees remembering how far the camera sees in each heading, then turn toward the heading with
  the most free space ahead (the deepest view: most of the room not yet seen up close), walk
  forward while the way ahead is clear (up to ``walk`` steps), and answer; it answers early when the
  belief's top probability reaches ``confident``.
* ``ppo``: a stable-baselines3 PPO or sb3-contrib RecurrentPPO model (``agents.ppo``), loaded from
  its zip; a recurrent model's LSTM state starts afresh at every episode.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np

from roomenv.errors import ConfigError

#: the active env's settings for policies (128x128: the speed target's resolution)
POLICY_ENV = dict(resolution=128, max_steps=20, step_cost=0.01)


class Policy:
    name = "policy"

    def __init__(self, env):
        base = env.unwrapped
        if not hasattr(base, "n_moves"):
            raise ConfigError(f"{self.name} acts in RoomClassifyActive-v0, not in {type(base).__name__}")
        self.n_moves, self.turn = base.n_moves, base.turn

    def reset(self):
        """Called at the start of every episode."""

    def answer(self, obs) -> int:
        if "belief" not in obs:
            raise ConfigError(f"{self.name} answers from the observation's 'belief': wrap the env in RoomBelief")
        return self.n_moves + int(np.argmax(obs["belief"]))

    def act(self, obs) -> int:
        raise NotImplementedError


class AnswerNowPolicy(Policy):
    name = "answer-now"

    def act(self, obs) -> int:
        return self.answer(obs)


class MoveThenAnswerPolicy(Policy):
    """``budget`` moves chosen by ``move()``, then the belief's answer."""

    def __init__(self, env, budget: int):
        super().__init__(env)
        self.budget, self.taken = int(budget), 0

    def reset(self):
        self.taken = 0

    def move(self) -> int:
        raise NotImplementedError

    def act(self, obs) -> int:
        if self.taken < self.budget:
            self.taken += 1
            return self.move()
        return self.answer(obs)


class RotatePolicy(MoveThenAnswerPolicy):
    name = "rotate"

    def __init__(self, env):
        super().__init__(env, budget=0)
        self.budget = max(1, round(2 * math.pi / self.turn))   # a full turn in place

    def move(self) -> int:
        return 1          # turn left


class RandomWalkPolicy(MoveThenAnswerPolicy):
    name = "random-walk"

    def __init__(self, env, budget: int = 12, seed: int = 0):
        super().__init__(env, budget)
        self.rng = np.random.default_rng(seed)

    def move(self) -> int:
        return int(self.rng.choice([0, 0, 1, 2]))   # forward twice as often as each turn


class GreedyPolicy(Policy):
    name = "greedy"

    def __init__(self, env, confident: float = 0.9, walk: int = 4, clear: float = 1.0):
        super().__init__(env)
        if "depth" not in env.observation_space.spaces:
            raise ConfigError("greedy reads 'depth' (how far it sees each way): add it to the env's obs_keys")
        self.confident, self.walk, self.clear = float(confident), int(walk), float(clear)
        self.n_turns = max(1, round(2 * math.pi / self.turn))
        self.max_steps = int(env.unwrapped.max_steps)
        self.reset()

    def reset(self):
        self.depths, self.plan, self.steps = [], None, 0

    @staticmethod
    def ahead(obs) -> float:
        """Median depth of the middle third of the view: how far the way ahead is clear."""
        depth = np.asarray(obs["depth"])
        h, w = depth.shape
        return float(np.median(depth[h // 3: 2 * h // 3, w // 3: 2 * w // 3]))

    def act(self, obs) -> int:
        self.steps += 1
        belief = np.exp(np.asarray(obs["belief"], dtype=np.float64))
        if belief.max() / belief.sum() >= self.confident or self.steps >= self.max_steps:
            return self.answer(obs)
        if len(self.depths) < self.n_turns:            # look around first
            self.depths.append(self.ahead(obs))
            return 1
        if self.plan is None:                          # then face the deepest heading (shortest way)
            best = int(np.argmax(self.depths))         # heading k: k left turns from the start
            turns = best if best <= self.n_turns // 2 else best - self.n_turns
            self.plan = [1] * turns if turns >= 0 else [2] * -turns
            self.walked = 0
        if self.plan:
            return self.plan.pop(0)
        if self.walked < self.walk and self.ahead(obs) > self.clear:
            self.walked += 1
            return 0
        return self.answer(obs)


def belief_name(env) -> str | None:
    """The name of the agent behind the env's :class:`~roomenv.wrappers.RoomBelief` (None without one)."""
    from roomenv.wrappers import RoomBelief

    while isinstance(env, gym.Wrapper):
        if isinstance(env, RoomBelief):
            return getattr(env.agent, "name", None)
        env = env.env
    return None


class PPOPolicy(Policy):
    """A trained stable-baselines3 PPO or RecurrentPPO model (the zip ``roomenv policy train``
    writes); it acts deterministically on :func:`roomenv.wrappers.policy_features` of the
    observation, carrying a recurrent model's LSTM state from step to step within an episode."""

    name = "ppo"

    def __init__(self, env, path: str, loaded: tuple | None = None, answer_threshold: float | None = None):
        """``loaded``: ``agents.ppo.load_model(path)``'s (model, space), where the caller has read it.
        ``answer_threshold`` (PPO models only): answer when the model's probability of its answer
        action is at least this, else take its most probable move, instead of its most probable
        action (None, the default); above 1 it never answers (``eval.answer_thresholds`` plays so)."""
        super().__init__(env)
        from agents.ppo import load_model, trained_env_settings

        self.model, self.space = loaded if loaded is not None else load_model(path)
        if answer_threshold is not None:
            if isinstance(answer_threshold, bool) or not isinstance(answer_threshold, (int, float)) \
                    or not answer_threshold > 0:
                raise ConfigError(f"answer_threshold must be a positive number, got {answer_threshold!r}")
            if type(self.model).__name__ != "PPO":
                raise ConfigError(f"answer_threshold reads a PPO model's action probabilities; {path} is a "
                                  f"{type(self.model).__name__} model: evaluate it without one")
        self.answer_threshold = answer_threshold
        #: the model's probability of each action (moves, then answer) at the last step, where it has
        #: an ``answer_threshold``
        self.probabilities: np.ndarray | None = None
        trained, base = trained_env_settings(path), env.unwrapped
        here = {"resolution": (base.width, base.height), "max_steps": base.max_steps,
                "visible_range": base.visible_range, "belief": belief_name(env)}
        differ = [key for key in here if trained is not None and trained[key] != here[key]
                  and not (key == "belief" and None in (trained[key], here[key]))]
        if differ:
            warnings.warn(f"{path} was trained with " + ", ".join(f"{k}={trained[k]}" for k in differ) + " (its "
                          "training.json) but acts in an env with " + ", ".join(f"{k}={here[k]}" for k in differ),
                          stacklevel=2)
        self.max_steps = float(base.max_steps)
        from roomenv.wrappers import MIRROR_MODES, MirrorFrame, Motion, Novelty

        self.novelty, self.motion = Novelty(), Motion(base.turn)
        #: a model trained with mirror "deeper-left" acts in that frame (MirrorEpisodes); "random" was
        #: only a training augmentation
        mirror = getattr(self.model, "roomenv_mirror", None)
        if mirror not in (None, *MIRROR_MODES):
            raise ConfigError(f"the PPO model {path} was trained in mirror mode {mirror!r}, which this roomenv does "
                              f"not know (it knows {', '.join(MIRROR_MODES)})")
        self.frame = MirrorFrame(mirror) if mirror == "deeper-left" else None
        self.state, self.episode_start = None, np.ones((1,), dtype=bool)
        missing = [k for k in ("depth", "rgb") if k in self.space.spaces and k not in env.observation_space.spaces]
        if missing:
            raise ConfigError(f"the PPO model {path} reads {missing}: add them to the env's obs_keys")

    def reset(self):
        self.state, self.episode_start = None, np.ones((1,), dtype=bool)

    def act(self, obs) -> int:
        from roomenv.wrappers import policy_features

        features = policy_features(obs, self.max_steps, self.space, self.novelty, self.motion)
        if self.frame is not None:
            if self.episode_start[0]:
                self.frame.start(features)
            features = self.frame.features(features)
        if self.answer_threshold is None:
            action, self.state = self.model.predict(features, state=self.state, episode_start=self.episode_start,
                                                    deterministic=True)
        else:
            self.probabilities = self.action_probabilities(features)
            action = self.n_moves if self.probabilities[self.n_moves] >= self.answer_threshold else \
                int(np.argmax(self.probabilities[:self.n_moves]))
        self.episode_start = np.zeros((1,), dtype=bool)
        action = int(action) if self.frame is None else self.frame.action(action)
        self.motion.moved(action)
        return action if action < self.n_moves else self.answer(obs)

    def action_probabilities(self, features) -> np.ndarray:
        """The model's probability of each of its actions (moves, then answer) given ``features``."""
        import torch

        with torch.no_grad():
            tensor, _ = self.model.policy.obs_to_tensor(features)
            return self.model.policy.get_distribution(tensor).distribution.probs[0].cpu().numpy()


POLICIES = {"answer-now": AnswerNowPolicy, "rotate": RotatePolicy, "random-walk": RandomWalkPolicy,
            "greedy": GreedyPolicy}


def check_policy_name(name: str) -> str:
    """``name`` if it names a scripted policy or a PPO model's zip; else a ConfigError listing them."""
    if not name.endswith(".zip") and name not in POLICIES:
        raise ConfigError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}, or a PPO model's .zip")
    return name


def make_policy(name: str, env, **options) -> Policy:
    """A scripted policy by name, or a PPO model by the path of its zip."""
    if check_policy_name(name).endswith(".zip"):
        return PPOPolicy(env, name, **options)
    return POLICIES[name](env, **options)
