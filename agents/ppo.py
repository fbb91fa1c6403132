"""A learned active-view-selection policy: stable-baselines3 PPO (MultiInputPolicy), or sb3-contrib's
RecurrentPPO (MultiInputLstmPolicy: an LSTM carries what the episode has shown, as habitat-lab's
recurrent baselines do), on
``RoomClassifyActive-v0`` wrapped in :class:`~roomenv.wrappers.RoomBelief` (a frozen classifier's
belief over room labels), :class:`~agents.ppo_features.AnswerFromBelief` (motions plus one "answer
now" action: the policy learns where to look and when to answer) and
:class:`~agents.ppo_features.PolicyFeatures` (belief, confidence, seen-object count, step count, depth
strips, optionally a downscaled rgb). Trained on the built-in train houses with vectorised envs
(one process each: every process creates its own EGL context), each episode a random room and a
random start pose drawn from the run's seed (a house's rooms for a while, then the next house).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import LinearSchedule
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from agents.model_zip import ALGOS, algorithm, load_model, record_spaces  # noqa: F401  (load_model: re-exported)
from agents.policies import POLICY_ENV, Policy
from agents.ppo_features import (MIRROR_MODES, AnswerFromBelief, MirrorFrame, Motion, Novelty, PolicyFeatures,
                                 policy_features)
from roomenv.errors import ConfigError
from roomenv.options import resolution
from roomenv.wrappers import RoomBelief, belief_seen_keys

#: defaults chosen to train within 30 minutes on 2 CPU cores (see docs/results.md)
DEFAULT_TIMESTEPS = 150_000
#: the step cost while training (evaluation keeps the env's 0.01): it teaches the policy to stop
#: once the belief stops improving. 0.02 had the best val return with the partial-view belief (0.517 against
#: 0.501 for 0.015); test rooms, 150,000 steps: 56.7% at 5.6 steps (0.015: 58.0% at 6.8; docs/results.md)
TRAIN_STEP_COST = 0.02
PPO_SETTINGS = dict(batch_size=256, n_epochs=10, learning_rate=3e-4, gamma=0.99, ent_coef=0.01)
#: env steps per PPO update, whatever the number of envs: each env collects ROLLOUT_STEPS // n_envs
ROLLOUT_STEPS = 1024
#: ``roomenv policy train --lr-decay``: constant learning rate and clip range (SB3's default), or both
#: decayed linearly to 0 over the run (habitat-lab's PPO: ``use_linear_lr_decay``, ``use_linear_clip_decay``),
#: so the final model is where the updates settled rather than one noisy update's result
LR_DECAYS = ("constant", "linear")
#: PPO's clip range (SB3's default), the start of its decay with ``lr_decay="linear"``
CLIP_RANGE = 0.2



def ppo_settings(n_envs: int, rollout_steps: int = ROLLOUT_STEPS) -> dict:
    """PPO's settings for ``n_envs`` envs: the same rollout (``rollout_steps`` env steps per update)
    split over the envs (``n_steps`` each), so more envs see more houses per update, not longer
    rollouts."""
    if n_envs < 1 or rollout_steps % n_envs or rollout_steps // n_envs < 2:
        raise ConfigError(f"n_envs must divide the rollout's {rollout_steps} steps into parts of 2 or more steps, "
                          f"got {n_envs}")
    return {"n_steps": rollout_steps // n_envs, **PPO_SETTINGS,
            "batch_size": min(PPO_SETTINGS["batch_size"], rollout_steps)}


def check_mirror(mirror: str | None, depth: bool) -> None:
    """Refuse a mirror mode the training env could not use, before anything is written or started."""
    if mirror is not None and mirror not in MIRROR_MODES:
        raise ConfigError(f"mirror mode must be one of {', '.join(MIRROR_MODES)}, got {mirror!r}")
    if mirror == "deeper-left" and not depth:
        raise ConfigError("mirror 'deeper-left' compares the depth strips of the first view: drop --no-depth")


class RandomStarts(gym.Wrapper):
    """Every reset draws a random room and a random start pose from this wrapper's generator
    (reproducible from ``seed``): ``per_scene`` episodes in the rooms of one random house, then the
    next house, so a house's mesh is loaded once per ``per_scene`` episodes, not at every reset."""

    def __init__(self, env: gym.Env, seed: int, per_scene: int = 32):
        super().__init__(env)
        self.rng, self.per_scene, self.count = np.random.default_rng(seed), int(per_scene), 0
        scenes: dict[str, list[int]] = {}
        for index, record in enumerate(env.unwrapped.records):
            scenes.setdefault(record.scene_id, []).append(index)
        self.scenes, self.rooms = list(scenes.values()), []

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.rng, self.count = np.random.default_rng(seed), 0
        if self.count % self.per_scene == 0:
            self.rooms = self.scenes[int(self.rng.integers(len(self.scenes)))]
        self.count += 1
        index = self.rooms[int(self.rng.integers(len(self.rooms)))]
        return self.env.reset(seed=int(self.rng.integers(2**31)), options={**(options or {}), "episode_index": index})


class BeliefShaping(gym.Wrapper):
    """Training reward shaping: ``coef`` x the change of the belief's probability of the right
    answer, potential-based (the potential is 0 once the episode ends), so it leaves the best policy
    unchanged while telling the policy early that looking around pays."""

    def __init__(self, env: gym.Env, coef: float = 1.0):
        super().__init__(env)
        self.coef, self.potential, self.labels = float(coef), 0.0, []

    def _potential(self, obs) -> float:
        return float(np.sum(np.asarray(obs["belief"])[self.labels]))

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.labels = list(info["label_indices"])
        self.potential = self._potential(obs)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        new = 0.0 if (terminated or truncated) else self._potential(obs)
        reward += self.coef * (new - self.potential)
        self.potential = new
        return obs, reward, terminated, truncated, info


class MirrorEpisodes(gym.Wrapper):
    """Episodes in a :class:`~agents.ppo_features.MirrorFrame`: ``mode`` "random" mirrors half the
    episodes (drawn from each reset's seed; training augmentation: a policy that learns alike on a
    room and its mirror image cannot prefer a turn direction for its own sake) and "deeper-left"
    those whose first view is deeper on the right (the policy then acts in the same frame in
    evaluation: :class:`PPOPolicy` reads the mode from the model). Without either,
    PPO always turns left, though turning toward the deeper half of the first view shows more of
    the room sooner."""

    def __init__(self, env: gym.Env, seed: int = 0, mode: str = "random"):
        super().__init__(env)
        if not isinstance(env, PolicyFeatures):
            raise ConfigError(f"MirrorEpisodes wraps PolicyFeatures (it mirrors the policy's inputs), got "
                              f"{type(env).__name__}")
        self.frame, self.rng = MirrorFrame(mode), np.random.default_rng(seed)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng([seed, 1])
        obs, info = self.env.reset(seed=seed, options=options)
        self.frame.start(obs, self.rng)
        return self.frame.features(obs), {**info, "mirrored": self.frame.mirrored}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.frame.action(action))
        return self.frame.features(obs), reward, terminated, truncated, {**info, "mirrored": self.frame.mirrored}


def training_env(split: str, belief_agent, seed: int, depth: bool = True, rgb_size: int | None = None,
                 shaping: float = 1.0, held_out: dict | None = None, mirror: str | None = None, **env_kwargs):
    """One training env: the active env, its belief (``held_out``: per-house cross-fitted agents, see
    :func:`eval.policy_eval.cross_fit_beliefs`), the answer action, the policy features and, with
    ``mirror`` (a mode of :data:`agents.ppo_features.MIRROR_MODES`), :class:`MirrorEpisodes`."""
    belief_reads = set(getattr(belief_agent, "needs", ()))
    keys = ["visible_objects", "seen_objects", "steps"] + (["depth"] if depth else []) + \
        (["rgb"] if rgb_size or "rgb" in belief_reads else []) + list(belief_seen_keys(belief_agent))
    env = gym.make("RoomClassifyActive-v0", split=split, obs_keys=tuple(keys),
                   **{**POLICY_ENV, "step_cost": TRAIN_STEP_COST, "progress": False, **env_kwargs})
    env = PolicyFeatures(AnswerFromBelief(RoomBelief(env, belief_agent, held_out=held_out)), rgb_size=rgb_size)
    if mirror:
        env = MirrorEpisodes(env, seed, mode=mirror)
    return RandomStarts(BeliefShaping(env, shaping) if shaping else env, seed)


def train_ppo(belief_agent, out: str | Path, timesteps: int = DEFAULT_TIMESTEPS, n_envs: int = 2, seed: int = 0,
              split: str = "train", depth: bool = True, rgb_size: int | None = None, progress: bool = True,
              checkpoints: int = 4, held_out: dict | None = None, algo: str = "ppo",
              rollout_steps: int = ROLLOUT_STEPS, mirror: str | None = None, lr_decay: str = "constant",
              **env_kwargs) -> dict:
    """Train PPO or RecurrentPPO (``algo``, see :data:`ALGOS`; ``held_out``: cross-fitted beliefs per
    training house, which take the place of ``belief_agent`` there); write ``model.zip`` (SB3's
    checkpoint), ``checkpoint_<steps>.zip`` along the way and ``training.json`` (settings, the curve
    of mean episode return and length; ``eval.policy_eval.plot_training`` draws it). ``lr_decay``:
    see :data:`LR_DECAYS`."""
    if timesteps < 1 or n_envs < 1:
        raise ConfigError(f"timesteps and n_envs must be positive, got {timesteps} and {n_envs}")
    settings = ppo_settings(n_envs, rollout_steps)
    cls, policy, policy_kwargs = algorithm(algo)
    if not depth and "depth" in getattr(belief_agent, "needs", ()):
        raise ConfigError("the belief reads depth, so the training env renders it and the policy would see it: "
                          "drop --no-depth or use a belief that reads no depth")
    check_mirror(mirror, depth)
    schedules = decay_schedules(lr_decay, settings["learning_rate"])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    factories = [_factory(split, belief_agent, seed + 1000 * i, depth, rgb_size, out / f"monitor_{i}",
                          {**env_kwargs, "held_out": held_out, "mirror": mirror}) for i in range(n_envs)]
    # processes are started fresh (forkserver), never forked from a process that has rendered
    vec = SubprocVecEnv(factories, start_method="forkserver") if n_envs > 1 else DummyVecEnv(factories)
    try:
        model = cls(policy, vec, seed=seed, verbose=0, device="cpu", policy_kwargs=policy_kwargs or None,
                    **{**settings, **schedules})
        model.roomenv_mirror = mirror   # saved in the zip: PPOPolicy acts in the same frame
        record_spaces(model, {name: [schedule.start, schedule.end] for name, schedule in schedules.items()})
        every = max(settings["n_steps"], timesteps // max(1, checkpoints) // n_envs)
        model.learn(total_timesteps=timesteps, progress_bar=progress,
                    callback=CheckpointCallback(every, str(out), name_prefix="checkpoint"))
        model.save(out / "model.zip")
    finally:
        vec.close()
    curve = training_curve(out, n_envs)
    # PPO trains whole rollouts: what was trained, which may pass what was asked for
    summary = {"algo": algo, "timesteps": int(model.num_timesteps), "timesteps_requested": timesteps, "n_envs": n_envs, "seed": seed, "split": split, "depth": depth,
               "rgb_size": rgb_size, "ppo": recorded_settings(settings, lr_decay), "policy_kwargs": policy_kwargs,
               "env": env_kwargs,
               "cross_fitted": bool(held_out), "mirror": mirror, "lr_decay": lr_decay, "curve": curve}
    (out / "training.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def decay_schedules(lr_decay: str, learning_rate: float) -> dict:
    """PPO's ``learning_rate`` and ``clip_range`` for ``lr_decay`` (:data:`LR_DECAYS`): none to add for
    "constant"; for "linear", SB3 schedules of the progress remaining, from their start to 0."""
    if lr_decay not in LR_DECAYS:
        raise ConfigError(f"lr_decay must be one of {', '.join(LR_DECAYS)}, got {lr_decay!r}")
    if lr_decay == "constant":
        return {}
    return {"learning_rate": LinearSchedule(learning_rate, 0.0, 1.0), "clip_range": LinearSchedule(CLIP_RANGE, 0.0, 1.0)}


def recorded_settings(settings: dict, lr_decay: str) -> dict:
    """PPO's settings as training.json records them: the learning rate and clip range at the start
    and, as ``final_learning_rate`` / ``final_clip_range``, at the end of the run (0 when decayed)."""
    decayed = lr_decay != "constant"
    return {**settings, "clip_range": CLIP_RANGE,
            "final_learning_rate": 0.0 if decayed else settings["learning_rate"],
            "final_clip_range": 0.0 if decayed else CLIP_RANGE}


def _factory(split, belief_agent, seed, depth, rgb_size, monitor, env_kwargs):
    def make():
        return Monitor(training_env(split, belief_agent, seed, depth, rgb_size, **env_kwargs), str(monitor))
    return make


def training_curve(out: Path, n_envs: int, window: int = 200) -> list[dict]:
    """Mean return and length over windows of ``window`` episodes, in the order they ended."""
    rows = []
    for i in range(n_envs):
        path = Path(f"{out / f'monitor_{i}'}.monitor.csv")
        if path.is_file():
            lines = path.read_text().splitlines()[2:]
            rows += [tuple(map(float, line.split(",")[:3])) for line in lines if line]
    rows.sort(key=lambda r: r[2])   # (return, length, time)
    curve, steps = [], 0
    for start in range(0, len(rows), window):
        chunk = rows[start:start + window]
        steps += sum(r[1] for r in chunk)
        curve.append({"timesteps": int(steps), "episodes": start + len(chunk),
                      "mean_return": float(np.mean([r[0] for r in chunk])),
                      "mean_length": float(np.mean([r[1] for r in chunk]))})
    return curve


def trained_env_settings(path: str | Path) -> dict | None:
    """The env settings a model was trained with (resolution as (width, height), max_steps,
    visible_range) and its belief's agent (None where training.json does not say), from the
    ``training.json`` beside it; None where there is none to read."""
    summary = Path(path).parent / "training.json"
    try:
        written = json.loads(summary.read_text())
        env = written.get("env", {})
        return {"resolution": resolution(env.get("resolution", POLICY_ENV["resolution"])),
                "max_steps": env.get("max_steps", POLICY_ENV["max_steps"]), "visible_range": env.get("visible_range"),
                "belief": (written.get("belief") or {}).get("agent")}
    except (OSError, ValueError, AttributeError, ConfigError):   # none, or not one train_ppo wrote
        return None


def belief_name(env) -> str | None:
    """The name of the agent behind the env's :class:`~roomenv.wrappers.RoomBelief` (None without one)."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, RoomBelief):
            return getattr(env.agent, "name", None)
        env = env.env
    return None


class PPOPolicy(Policy):
    """A trained stable-baselines3 PPO or RecurrentPPO model (the zip ``roomenv policy train``
    writes); it acts deterministically on :func:`agents.ppo_features.policy_features` of the
    observation, carrying a recurrent model's LSTM state from step to step within an episode."""

    name = "ppo"

    def __init__(self, env, path: str, loaded: tuple | None = None, answer_threshold: float | None = None):
        """``loaded``: ``agents.ppo.load_model(path)``'s (model, space), where the caller has read it.
        ``answer_threshold`` (PPO models only): answer when the model's probability of its answer
        action is at least this, else take its most probable move, instead of its most probable
        action (None, the default); above 1 it never answers (``eval.answer_thresholds`` plays so)."""
        super().__init__(env)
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
        with torch.no_grad():
            tensor, _ = self.model.policy.obs_to_tensor(features)
            return self.model.policy.get_distribution(tensor).distribution.probs[0].cpu().numpy()
