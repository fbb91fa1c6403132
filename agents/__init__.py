"""Room-classification agents. ``make_agent(name, env_or_labels, **options)`` builds one by name."""

from __future__ import annotations

import importlib
import inspect
import numbers

import numpy as np

from roomenv.errors import ConfigError, RoomenvError

#: agent name -> "module:Class"
REGISTRY = {
    "majority": "agents.baselines:MajorityAgent",
    "random": "agents.baselines:RandomAgent",
    "logreg": "agents.baselines:LogRegAgent",
    "logreg-nearby": "agents.nearby_objects:NearbyObjectsAgent",
    "logreg-in-room": "agents.in_room_objects:InRoomObjectsAgent",
    "subset-logreg": "agents.subset_logreg:SubsetLogRegAgent",
    "statistical": "agents.statistical:StatisticalAgent",
    "zero-shot-lm": "agents.zero_shot_lm:ZeroShotLMAgent",
    "embedding-mlp": "agents.embedding_mlp:EmbeddingMLPAgent",
    "graphsage": "agents.graphsage:GraphSageAgent",
    "structured-lm": "agents.structured_lm:StructuredLMAgent",
    "zero-shot-embedding": "agents.zero_shot_embedding:ZeroShotEmbeddingAgent",
    "zero-shot-ensemble": "agents.zero_shot_embedding:ZeroShotEnsembleAgent",
    "ensemble": "agents.ensemble:EnsembleAgent",
    "cnn": "agents.cnn:CNNAgent",
    "fused": "agents.fused:FusedAgent",
    "depth-geometry": "agents.depth_geometry:DepthGeometryAgent",
    "color-histogram": "agents.color_histogram:ColorHistogramAgent",
    "visible-objects": "agents.visible_objects:VisibleObjectsAgent",
    "clip": "agents.clip:CLIPAgent",
    "blip-vqa": "agents.blip_vqa:BlipVQAAgent",
    "blip2-caption": "agents.blip2_caption:Blip2CaptionAgent",
}
#: named variants: agent name -> (registered agent, default options)
VARIANTS = {
    "zero-shot-lm-proxy": ("zero-shot-lm", {"informativeness": "proxy"}),
    "statistical-k3": ("statistical", {"k": 3}),
    "ensemble-graph": ("ensemble", {"members": ["logreg", "embedding-mlp", "graphsage"]}),
    "structured-lm-no-positions": ("structured-lm", {"positions": False}),
    "structured-lm-no-size": ("structured-lm", {"room_size": False}),
    "structured-lm-language-only": ("structured-lm", {"positions": False, "room_size": False}),
    "cnn-scratch": ("cnn", {"weights": "random"}),
}


class UnknownAgentError(RoomenvError, ValueError):
    pass


def agent_class(name: str):
    name = VARIANTS.get(name, (name, {}))[0]
    if name not in REGISTRY:
        raise UnknownAgentError(f"unknown agent {name!r}; available: {', '.join([*REGISTRY, *VARIANTS])}")
    module, cls = REGISTRY[name].split(":")
    return getattr(importlib.import_module(module), cls)


def _parameters(name: str) -> dict[str, inspect.Parameter]:
    """The keyword parameters of an agent and the classes it builds on (the most derived first)."""
    parameters: dict[str, inspect.Parameter] = {}
    for c in agent_class(name).__mro__:
        if "__init__" in c.__dict__:
            for n, p in inspect.signature(c.__init__).parameters.items():
                parameters.setdefault(n, p)
    for n in ("self", "args", "kwargs"):
        parameters.pop(n, None)
    return parameters


def agent_options(name: str) -> set[str]:
    """The option names an agent (or a class it builds on) takes."""
    return set(_parameters(name))


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _is_whole(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _option_problem(option: str, default, value) -> str | None:
    """What is wrong with ``value`` for an option whose default is ``default`` (None when nothing)."""
    if value is None or default is None or default is inspect.Parameter.empty:
        return None
    if isinstance(default, bool):
        return None if isinstance(value, (bool, np.bool_)) else "must be true or false"
    if isinstance(default, int):
        if not _is_whole(value):
            return "must be a whole number"
        return "must not be negative" if option == "seed" and value < 0 else None
    if isinstance(default, (tuple, list)):   # e.g. prompts, members, ks: a list of what the default holds
        if not isinstance(value, (tuple, list)):
            return "must be a list"
        if all(isinstance(d, str) for d in default) and not all(isinstance(v, str) for v in value):
            return "must be a list of strings"
        if all(_is_whole(d) for d in default) and not all(_is_whole(v) for v in value):
            return "must be a list of whole numbers"
        return None
    if isinstance(default, float):
        if not _is_number(value):
            return "must be a number"
        if not np.isfinite(value):   # JSON options may say NaN or Infinity (or 1e400)
            return "must be a finite number"
        if (option == "C" or option.endswith("_C")) and not value > 0:
            return "must be positive (an inverse regularisation strength)"
        return None
    if isinstance(default, str) and not isinstance(value, str):
        return "must be a string"
    return None


def check_options(name: str, options: dict):
    """A clear error for an option the agent (or a class it builds on) does not take, or a value of
    the wrong type (judged by the option's default) or, for a regularisation strength C, not positive."""
    parameters = _parameters(name)
    unknown = sorted(set(options) - set(parameters))
    if unknown:
        raise ConfigError(f"agent {name!r} has no option(s) {unknown}; its options: "
                         f"{sorted(set(parameters) - {'room_labels', 'object_vocabulary', 'label_space'})}")
    for option, value in options.items():
        problem = _option_problem(option, parameters[option].default, value)
        if problem:
            raise ConfigError(f"agent {name!r} option {option!r} {problem}, got {value!r}")


def make_agent(name: str, room_labels, object_vocabulary, label_space: str, **options):
    defaults = VARIANTS.get(name, (name, {}))[1]
    cls = agent_class(name)
    check_options(name, options)
    agent = cls(room_labels, object_vocabulary, label_space, **{**defaults, **options})
    agent.name = name
    return agent
