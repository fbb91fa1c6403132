"""A learned active-view-selection policy: stable-baselines3 PPO (MultiInputPolicy), or sb3-contrib's
RecurrentPPO (MultiInputLstmPolicy: an LSTM carries what the episode has shown, as habitat-lab's
recurrent baselines do), on ``RoomClassifyActive-v0`` wrapped in
:class:`~roomenv.wrappers.RoomBelief` (a frozen classifier's belief over room labels),
:class:`~agents.ppo_features.AnswerFromBelief` (motions plus one "answer now" action: the policy
learns where to look and when to answer) and :class:`~agents.ppo_features.PolicyFeatures` (belief,
confidence, seen-label count, step count, novelty, motion, depth strips; optionally a downscaled
rgb), in the mirror frame of :data:`DEFAULT_MIRROR`. Trained on the built-in train houses with
vectorised envs (one process each: every process creates its own EGL context), each episode a
random room and a random start pose drawn from the run's seed (a house's rooms for a while, then
the next house); the run's files are :class:`~agents.policy_run.PolicyRun`'s. :class:`PPOPolicy`
plays a trained model.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from agents.model_zip import ALGOS, algorithm, load_model, record_spaces  # noqa: F401  (load_model: re-exported)
from agents.policies import POLICY_ENV, Policy
from agents.policy_run import CHECKPOINT_PREFIX, PolicyRun
from agents.ppo_features import (MIRROR_MODES, AnswerFromBelief, MirrorFrame, Motion, Novelty, PolicyFeatures,
                                 policy_features)
from roomenv.errors import ConfigError
from roomenv.wrappers import RoomBelief, belief_seen_keys

#: environment steps, chosen to train with the default belief within 30 minutes on 2 CPU cores (150,000
#: took 44 min on the built-in set v3; docs/results.md)
DEFAULT_TIMESTEPS = 75_000
#: vectorised training envs, one process each: they share each update's ROLLOUT_STEPS, so more envs see
#: more houses per update (8 trained in half the time of 2 on 2 cores, and did no worse; docs/results.md)
DEFAULT_N_ENVS = 8
#: the step cost while training (evaluation keeps the env's 0.01): it teaches the policy to stop once the
#: belief stops improving; 0.005 had the best val return with the in-room x depth belief (docs/results.md)
TRAIN_STEP_COST = 0.005
PPO_SETTINGS = dict(batch_size=256, n_epochs=10, learning_rate=3e-4, gamma=0.99, ent_coef=0.01, clip_range=0.2)
#: env steps per PPO update, whatever the number of envs: each env collects ROLLOUT_STEPS // n_envs
ROLLOUT_STEPS = 1024
#: the mirror frame a policy is trained in by default: episodes whose first view is deeper on the right
#: are seen mirrored, so the policy's "left" turns toward the deeper half (PPO otherwise always turns left)
DEFAULT_MIRROR = "deeper-left"


def ppo_settings(n_envs: int, rollout_steps: int = ROLLOUT_STEPS) -> dict:
    """PPO's settings for ``n_envs`` envs: the same rollout (``rollout_steps`` env steps per update)
    split over the envs (``n_steps`` each), so more envs see more houses per update, not longer
    rollouts."""
    if n_envs < 1 or rollout_steps % n_envs or rollout_steps // n_envs < 2:
        raise ConfigError(f"n_envs must divide the rollout's {rollout_steps} steps into parts of 2 or more steps, "
                          f"got {n_envs}")
    return {"n_steps": rollout_steps // n_envs, **PPO_SETTINGS,
            "batch_size": min(PPO_SETTINGS["batch_size"], rollout_steps)}


def check_mirror(mirror: str | None) -> None:
    """Refuse a mirror mode the training env could not use, before anything is written or started."""
    if mirror is not None and mirror not in MIRROR_MODES:
        raise ConfigError(f"mirror mode must be one of {', '.join(MIRROR_MODES)}, got {mirror!r}")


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


def training_env(split: str, belief_agent, seed: int, rgb_size: int | None = None, shaping: float = 1.0,
                 mirror: str | None = None, **env_kwargs):
    """One training env: the active env (depth always: the policy reads its strips), its belief, the
    answer action, the policy features and, with ``mirror`` (a mode of
    :data:`agents.ppo_features.MIRROR_MODES`), :class:`MirrorEpisodes`."""
    belief_reads = set(getattr(belief_agent, "needs", ()))
    keys = ["visible_objects", "seen_objects", "steps", "depth"] + \
        (["rgb"] if rgb_size or "rgb" in belief_reads else []) + list(belief_seen_keys(belief_agent))
    env = gym.make("RoomClassifyActive-v0", split=split, obs_keys=tuple(keys),
                   **{**POLICY_ENV, "step_cost": TRAIN_STEP_COST, "progress": False, **env_kwargs})
    env = PolicyFeatures(AnswerFromBelief(RoomBelief(env, belief_agent)), rgb_size=rgb_size)
    if mirror:
        env = MirrorEpisodes(env, seed, mode=mirror)
    return RandomStarts(BeliefShaping(env, shaping) if shaping else env, seed)


def train_ppo(belief_agent, out: str | Path | PolicyRun, timesteps: int = DEFAULT_TIMESTEPS,
              n_envs: int = DEFAULT_N_ENVS, seed: int = 0, split: str = "train", rgb_size: int | None = None,
              progress: bool = True, checkpoints: int = 4, algo: str = "ppo", rollout_steps: int = ROLLOUT_STEPS,
              mirror: str | None = DEFAULT_MIRROR, **env_kwargs) -> dict:
    """Train PPO or RecurrentPPO (``algo``, see :data:`ALGOS`) in the run ``out`` (a
    :class:`~agents.policy_run.PolicyRun` or its directory): its ``model.zip``, checkpoints along the
    way and ``training.json`` (settings, the curve of mean episode return and length;
    ``eval.policy_eval.plot_training`` draws it). The record is returned."""
    if timesteps < 1 or n_envs < 1:
        raise ConfigError(f"timesteps and n_envs must be positive, got {timesteps} and {n_envs}")
    settings = ppo_settings(n_envs, rollout_steps)
    cls, policy, policy_kwargs = algorithm(algo)
    check_mirror(mirror)
    run = out if isinstance(out, PolicyRun) else PolicyRun(out)
    run.directory.mkdir(parents=True, exist_ok=True)
    factories = [_factory(split, belief_agent, seed + 1000 * i, rgb_size, run.monitor(i),
                          {**env_kwargs, "mirror": mirror}) for i in range(n_envs)]
    # processes are started fresh (forkserver), never forked from a process that has rendered
    vec = SubprocVecEnv(factories, start_method="forkserver") if n_envs > 1 else DummyVecEnv(factories)
    try:
        model = cls(policy, vec, seed=seed, verbose=0, device="cpu", policy_kwargs=policy_kwargs or None, **settings)
        model.roomenv_mirror = mirror   # saved in the zip: PPOPolicy acts in the same frame
        # a logger that writes nothing: SB3's default makes an empty folder in the temp dir per run
        model.set_logger(Logger(folder=None, output_formats=[]))
        record_spaces(model)
        every = max(settings["n_steps"], timesteps // max(1, checkpoints) // n_envs)
        model.learn(total_timesteps=timesteps, progress_bar=progress,
                    callback=CheckpointCallback(every, str(run.directory), name_prefix=CHECKPOINT_PREFIX))
        model.save(run.model)
    finally:
        vec.close()
    # PPO trains whole rollouts: what was trained, which may pass what was asked for
    summary = {"algo": algo, "timesteps": int(model.num_timesteps), "timesteps_requested": timesteps,
               "n_envs": n_envs, "seed": seed, "split": split, "rgb_size": rgb_size, "ppo": settings,
               "policy_kwargs": policy_kwargs, "env": env_kwargs, "mirror": mirror,
               "curve": training_curve(run, n_envs)}
    run.write_record(summary)
    return summary


def _factory(split, belief_agent, seed, rgb_size, monitor, env_kwargs):
    def make():
        return Monitor(training_env(split, belief_agent, seed, rgb_size, **env_kwargs), str(monitor))
    return make


def training_curve(run: PolicyRun, n_envs: int, window: int = 200) -> list[dict]:
    """Mean return and length over windows of ``window`` episodes, in the order they ended."""
    rows = []
    for path in run.monitor_files(n_envs):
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
        trained, base = PolicyRun.of_model(path).env_settings(), env.unwrapped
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
