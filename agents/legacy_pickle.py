"""Converting an agent pickle written by roomenv before 0.4 into an agent file, once, when asked.

This is the only module of roomenv that unpickles anything, and only ``roomenv agent convert``
calls it: unpickling runs whatever code the file holds, so convert only files you trust.
"""

from __future__ import annotations

import pickle
from pathlib import Path

from agents.agent_file import AgentFileError, class_named
from agents.base import Agent, agent_from_state
from roomenv.errors import MissingFileError


def convert_pickled_agent(old: str | Path, new: str | Path) -> Agent:
    """Read an agent pickle that roomenv before 0.4 wrote, once, and write it as an agent file.
    Unpickling runs whatever code the file holds: call this only on a file you trust."""
    old = Path(old)
    if not old.is_file():
        raise MissingFileError(f"agent file not found: {old}")
    try:
        with open(old, "rb") as handle:
            saved = pickle.load(handle)   # noqa: S301  (the caller vouched for this file)
    except Exception as error:   # noqa: BLE001  (pickle raises many kinds on a file it cannot read)
        raise AgentFileError(f"{old}: not a pickled agent ({type(error).__name__}: {error})") from None
    if isinstance(saved, Agent):
        agent = saved
    elif isinstance(saved, dict) and isinstance(saved.get("state"), dict) and "agent_class" in saved:
        saved_class = class_named(saved["agent_class"])
        if saved_class is None or not issubclass(saved_class, Agent):
            raise AgentFileError(f"{old} holds an agent of class {saved['agent_class']!r}, which this roomenv "
                                 "does not have")
        agent = agent_from_state(old, saved_class, saved["state"])
    else:
        raise AgentFileError(f"{old}: not an agent pickle written by roomenv's Agent.save")
    agent.save(new)
    return agent
