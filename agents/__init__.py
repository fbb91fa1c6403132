"""Room-classification agents. ``make_agent(name, env_or_labels, **options)`` builds one by name."""

from __future__ import annotations

import importlib
import inspect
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


def agent_options(name: str) -> set[str]:
    """The option names an agent (or a class it builds on) takes."""
    cls = agent_class(name)
    return {n for c in cls.__mro__ if "__init__" in c.__dict__
            for n in inspect.signature(c.__init__).parameters} - {"self", "args", "kwargs"}


def check_options(name: str, options: dict):
    """A clear error for an option the agent (or a class it builds on) does not take."""
    accepted = agent_options(name)
    unknown = sorted(set(options) - accepted)
    if unknown:
        raise ConfigError(f"agent {name!r} has no option(s) {unknown}; its options: "
                         f"{sorted(accepted - {'room_labels', 'object_vocabulary', 'label_space'})}")


def make_agent(name: str, room_labels, object_vocabulary, label_space: str, **options):
    defaults = VARIANTS.get(name, (name, {}))[1]
    cls = agent_class(name)
    check_options(name, options)
    agent = cls(room_labels, object_vocabulary, label_space, **{**defaults, **options})
    agent.name = name
    return agent
