"""Reading a stable-baselines3 model zip without unpickling anything in it.

SB3 stores what JSON cannot hold (the policy class, the spaces, the schedules) as cloudpickles
in the zip's ``data`` entry, and ``PPO.load`` unpickles them: a zip from someone else could run
any code. roomenv's training records its spaces in plain JSON as the model attribute
``roomenv_spaces`` (saved in ``data`` with the model and every checkpoint); :func:`load_model`
rebuilds the spaces and the policy class from that and SB3's own JSON, hands SB3 every pickled
entry as a ``custom_objects`` replacement so that none is unpickled, and refuses a pickled entry
it has no replacement for. The weights (``policy.pth``) SB3 reads with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import importlib
import json
import math
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np

from roomenv.errors import ConfigError, MissingFileError

#: ``roomenv policy train --algo``: (module, class, SB3 policy, policy keyword arguments)
ALGOS = {"ppo": ("stable_baselines3", "PPO", "MultiInputPolicy", {}),
         "recurrent-ppo": ("sb3_contrib", "RecurrentPPO", "MultiInputLstmPolicy", {"lstm_hidden_size": 64})}
#: the pickled entries of an SB3 PPO / RecurrentPPO zip that load_model replaces
REPLACED = ("policy_class", "observation_space", "action_space", "rollout_buffer_class", "clip_range", "lr_schedule",
            "learning_rate", "_last_obs", "_last_original_obs", "_last_episode_starts", "_last_lstm_states",
            "ep_info_buffer", "ep_success_buffer")
#: what training leaves behind (the last rollout's observations, the episode log): not needed to act
TRAINING_STATE = ("_last_obs", "_last_original_obs", "_last_episode_starts", "_last_lstm_states", "ep_info_buffer",
                  "ep_success_buffer")
#: the model attribute that holds the spaces in JSON
SPACES_ATTRIBUTE = "roomenv_spaces"


def algorithm(algo: str):
    """(the SB3 algorithm class, its policy name, the policy's keyword arguments) for ``algo``."""
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; available: {', '.join(ALGOS)}")
    module, name, policy, policy_kwargs = ALGOS[algo]
    try:
        cls = getattr(importlib.import_module(module), name)
    except ImportError:
        raise ConfigError(f"--algo {algo} needs the '{module.replace('_', '-')}' package: pip install "
                          f"{module.replace('_', '-')}") from None
    return cls, policy, dict(policy_kwargs)


def space_to_json(space: gym.Space) -> dict:
    """A Box, Discrete, MultiBinary, MultiDiscrete or Dict space as plain JSON values."""
    if isinstance(space, gym.spaces.Dict):
        return {"type": "Dict", "spaces": {key: space_to_json(value) for key, value in space.spaces.items()}}
    if isinstance(space, gym.spaces.Box):
        return {"type": "Box", "shape": list(space.shape), "dtype": space.dtype.str,
                "low": space.low.tolist(), "high": space.high.tolist()}
    if isinstance(space, gym.spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, gym.spaces.MultiBinary):
        return {"type": "MultiBinary", "n": np.asarray(space.n).tolist()}
    if isinstance(space, gym.spaces.MultiDiscrete):
        return {"type": "MultiDiscrete", "nvec": space.nvec.tolist()}
    raise ConfigError(f"a policy's space must be Box, Discrete, MultiBinary, MultiDiscrete or Dict, not {space}")


def space_from_json(value, where: str) -> gym.Space:
    """The space :func:`space_to_json` described; a ConfigError naming ``where`` for anything else."""
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: a space description must be an object, got {str(value)[:60]!r}")
    kind = value.get("type")
    try:
        if kind == "Dict" and isinstance(value.get("spaces"), dict):
            return gym.spaces.Dict({str(key): space_from_json(item, f"{where}.{key}")
                                    for key, item in value["spaces"].items()})
        if kind == "Box":
            dtype = np.dtype(value["dtype"])
            if dtype.kind not in "fiub":
                raise ValueError(f"dtype {dtype}")
            shape = tuple(int(n) for n in value["shape"])
            if math.prod(shape) > 10_000_000:
                raise ValueError(f"shape {shape} is implausibly large")
            return gym.spaces.Box(np.asarray(value["low"], dtype=dtype).reshape(shape),
                                  np.asarray(value["high"], dtype=dtype).reshape(shape), shape, dtype)
        if kind == "Discrete":
            return gym.spaces.Discrete(int(value["n"]), start=int(value.get("start", 0)))
        if kind == "MultiBinary":
            return gym.spaces.MultiBinary(value["n"])
        if kind == "MultiDiscrete":
            return gym.spaces.MultiDiscrete(np.asarray(value["nvec"], dtype=np.int64))
    except (TypeError, ValueError, KeyError, OverflowError, AssertionError) as error:
        raise ConfigError(f"{where}: a {kind} space it cannot read ({type(error).__name__}: {error})") from None
    raise ConfigError(f"{where}: unknown space type {str(kind)[:40]!r}")


def record_spaces(model, schedules: dict | None = None) -> None:
    """Give a model its spaces in JSON, and its learning-rate and clip-range schedules as
    ``{name: [start, end]}`` (linear in the progress; none: constant), saved in its zip for
    :func:`load_model` to read."""
    setattr(model, SPACES_ATTRIBUTE, {"observation_space": space_to_json(model.observation_space),
                                      "action_space": space_to_json(model.action_space),
                                      "schedules": schedules or {}})


def _schedule(spaces: dict, name: str, constant: float):
    """The schedule ``record_spaces`` recorded for ``name`` (SB3's LinearSchedule), else ``constant``."""
    from stable_baselines3.common.utils import ConstantSchedule, LinearSchedule

    ends = (spaces.get("schedules") or {}).get(name) if isinstance(spaces.get("schedules"), dict) else None
    if isinstance(ends, list) and len(ends) == 2 and all(isinstance(v, (int, float)) and math.isfinite(v) for v in ends):
        return LinearSchedule(float(ends[0]), float(ends[1]), 1.0)
    return ConstantSchedule(constant)


def load_model(path: str | Path):
    """(model, its observation space) from a zip that ``train_ppo`` wrote: PPO or RecurrentPPO,
    told apart by the policy class the zip records. Nothing in the zip is unpickled."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"PPO model not found: {path}")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, RecursionError) as error:
        raise ConfigError(f"{path}: not a stable-baselines3 PPO model ({type(error).__name__}: "
                          f"{str(error)[:200]})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a stable-baselines3 PPO model (its data is not an object)")
    pickled = sorted(key for key, value in data.items() if isinstance(value, dict) and ":serialized:" in value)
    unknown = [key for key in pickled if key not in REPLACED]
    if unknown:
        raise ConfigError(f"{path}: its data pickles {', '.join(unknown)}, which roomenv never writes there; "
                          "roomenv does not unpickle files (they can run code)")
    spaces = data.get(SPACES_ATTRIBUTE)
    if not isinstance(spaces, dict):
        raise ConfigError(f"{path}: this model zip records its spaces only as pickles (written by stable-baselines3 "
                          "itself or by roomenv before 0.4), which roomenv does not open because they can run code: "
                          "retrain it with roomenv policy train")
    observation_space = space_from_json(spaces.get("observation_space"), f"{path}: observation_space")
    action_space = space_from_json(spaces.get("action_space"), f"{path}: action_space")
    policy_module = str((data.get("policy_class") or {}).get("__module__", ""))
    cls, policy_name, _ = algorithm("recurrent-ppo" if policy_module.startswith("sb3_contrib") else "ppo")
    rate = data.get("learning_rate")
    rate = float(rate) if isinstance(rate, (int, float)) and not isinstance(rate, bool) else 0.0
    replacements = {"policy_class": cls.policy_aliases[policy_name], "observation_space": observation_space,
                    "action_space": action_space, "rollout_buffer_class": None, "clip_range": _schedule(spaces, "clip_range", 0.2),
                    "lr_schedule": _schedule(spaces, "learning_rate", rate)}
    replacements["learning_rate"] = replacements["lr_schedule"]   # SB3 rebuilds lr_schedule from it
    replacements.update({key: None for key in TRAINING_STATE if key in pickled})
    try:
        model = cls.load(path, device="cpu", custom_objects=replacements, print_system_info=False)
    except Exception as error:   # noqa: BLE001  (SB3 raises zipfile, torch and key errors alike)
        message = str(error).splitlines()[0][:300] if str(error) else ""
        raise ConfigError(f"{path}: not a stable-baselines3 PPO model roomenv can read ({type(error).__name__}: "
                          f"{message})") from None
    return model, model.observation_space
