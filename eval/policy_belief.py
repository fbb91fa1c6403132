"""The belief of ``roomenv policy train`` and ``policy eval``: which one the flags ask for, the one a
run saved, and the checks that a PPO model is evaluated with the belief it learned to read.

Without belief flags, ``policy train`` trains :data:`eval.policy_eval.DEFAULT_BELIEF` and saves it in
its run; ``policy eval`` of a run's model reads that saved belief back (checked byte for byte by the
SHA-256 in training.json), and of scripted policies alone trains the default. ``--belief-file`` uses
a saved belief; ``--belief``, ``--belief-options`` and ``--belief-houses`` train another.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym

from agents.base import Agent
from agents.policy_run import BELIEF, PolicyRun, file_sha256
from eval.policy_eval import DEFAULT_BELIEF, ENV_ID, fit_belief_agent, house_source
from roomenv.errors import ConfigError
from roomenv.scene.builtin import house_dir, split_seeds
from roomenv.scene.mp3d import find_scenes


def add_belief_options(parser):
    parser.add_argument("--belief", help=f"the belief's agent, trained on the partial views of the train split "
                        f"(default {DEFAULT_BELIEF[0]} with {json.dumps(DEFAULT_BELIEF[1])}: the in-room objects x "
                        "depth; policy eval of a run's model: the run's own belief)")
    parser.add_argument("--belief-options", type=json_object, metavar="JSON",
                        help='options of the belief\'s agent, e.g. \'{"C": 0.3}\' (an agent that reads depth, such as '
                        "fused, sums its scores over the views seen)")
    parser.add_argument("--belief-houses", metavar="DIR",
                        help="train the belief on the rooms of these houses too (Matterport3D layout, e.g. from "
                        "`roomenv houses generate`; no built-in val or test house), besides the train split's")
    parser.add_argument("--belief-file", metavar="FILE",
                        help=f"the belief saved in FILE (the {BELIEF} that `policy train` writes beside its "
                        "model) instead of one trained now; --belief, --belief-options and --belief-houses then "
                        "do not apply")


def json_object(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not JSON: {error}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object, got {text}")
    return value


@dataclass
class BeliefRequest:
    """The belief the flags ask to train: an agent, its options and extra houses (absolute path)."""

    agent: str
    options: dict
    houses: str | None

    def record(self) -> dict:
        """As training.json records it (partial views are the one kind of data a belief trains on)."""
        return {"agent": self.agent, "data": "views", "options": self.options, "houses": self.houses}

    def fit(self, progress: bool, view_env: dict):
        return fit_belief_agent(self.agent, data="views", progress=progress, view_env=view_env, houses=self.houses,
                                **self.options)


def training_flags(args) -> list[str]:
    """The flags given that say how to train a belief."""
    return [flag for flag, value in (("--belief", args.belief), ("--belief-options", args.belief_options),
                                     ("--belief-houses", args.belief_houses)) if value is not None]


def requested_belief(args) -> BeliefRequest:
    """The belief the flags ask for (the default without them), its houses checked."""
    if args.belief is None:
        agent, options = DEFAULT_BELIEF[0], {**DEFAULT_BELIEF[1], **(args.belief_options or {})}
    else:
        agent, options = args.belief, dict(args.belief_options or {})
    houses = None
    if args.belief_houses is not None:
        houses = check_houses("--belief-houses", args.belief_houses, "a belief trained on them")["data_path"]
    return BeliefRequest(agent, options, houses)


def saved_belief(args):
    """(the belief agent saved in --belief-file, the file's SHA-256), or (None, None) without it;
    checked and read before any work. The flags that say how to train a belief are refused with it."""
    if args.belief_file is None:
        return None, None
    given = training_flags(args)
    if given:
        raise ConfigError(f"--belief-file {args.belief_file} is a belief already trained; {', '.join(given)} "
                          "say how to train one: drop them")
    # Agent.load names a missing or foreign file; RoomBelief, another label space
    return Agent.load(args.belief_file), file_sha256(Path(args.belief_file))


def check_houses(flag: str, directory: str, trained: str) -> dict:
    """The env source of the houses in ``directory`` (``flag``'s value): every house read now, so a
    malformed one is named before any work, and no built-in val or test house among them."""
    names = {scene.name for scene in find_scenes(directory)}   # names a missing or empty directory
    evaluated = sorted(names & {house_dir(seed).name for seed in split_seeds("val") + split_seeds("test")})
    if evaluated:
        raise ConfigError(f"{flag} {directory} holds built-in val or test houses ({', '.join(evaluated)}): "
                          f"{trained} would be evaluated on the rooms it learned from")
    houses = house_source(directory)
    gym.make(ENV_ID, split="all", progress=False, **houses).close()
    return houses


def evaluation_belief(args, models: list[Path]):
    """(the belief agent to evaluate with, or None where it is still to be trained; the
    :class:`BeliefRequest` to train, or None; results.json's description of it): --belief-file;
    else the belief the flags ask for; else the runs' own saved belief, where every model given
    comes from a run that saved one and they are one; else the default. Each model's run is checked
    against it unless --any-belief; nothing is trained here (``request.fit`` does that)."""
    loaded, sha = saved_belief(args)
    if loaded is not None:
        for model in models if not args.any_belief else ():
            check_trained_belief(model, sha256=sha, given_file=args.belief_file)
        return loaded, None, {"belief_file": str(Path(args.belief_file).resolve()), "belief_sha256": sha}
    if not training_flags(args) and models:
        own = runs_own_belief(models)
        if own is not None:
            agent, run, sha = own
            return agent, None, {"belief_file": str(run.belief_path.resolve()), "belief_sha256": sha}
    request = requested_belief(args)
    for model in models if not args.any_belief else ():
        check_trained_belief(model, request=request)
    return None, request, {"belief": request.agent, "belief_data": "views", "belief_options": request.options,
                           "belief_houses": request.houses}


def runs_own_belief(models: list[Path]):
    """(agent, run, SHA-256) of the belief the models' runs saved, where each model's run records and
    keeps one and all are the same file; None where no run records one (models without a run's
    record are evaluated with the default belief). Runs that saved different beliefs are an error."""
    runs = [PolicyRun.of_model(model) for model in models]
    recorded = {str(run.directory): run.belief_sha256() for run in runs}
    if not any(recorded.values()):
        return None
    if len(set(recorded.values())) > 1:
        raise ConfigError("the models' runs were trained with different beliefs (" + ", ".join(
            f"{d}: {s[:12] + '...' if s else 'none saved'}" for d, s in recorded.items()) + "): evaluate them "
            "apart, or give the one belief to use as --belief-file (with --any-belief)")
    run = next(run for run in runs if recorded[str(run.directory)])
    agent, sha = run.load_belief()
    return agent, run, sha


def check_trained_belief(model: Path, request: BeliefRequest | None = None, sha256: str | None = None,
                         given_file: str | None = None):
    """Refuse to evaluate a PPO model with another belief than the one its run trained it with (as
    its training.json says): its answers would be silently worse. A model without a training.json
    beside it, or whose training.json names no belief (``agents.ppo.train_ppo`` called from Python),
    is not checked. A belief given as a file (``sha256``) must be the file the run saved, byte for
    byte; one the flags ask for (``request``) must be the one the record names."""
    run = PolicyRun.of_model(model)
    record = run.read_record()
    if record is None or "belief" not in record:
        return
    trained = record["belief"]
    if isinstance(trained, dict) and "sha256" in trained:
        if sha256 is not None:
            if sha256 != trained["sha256"]:
                raise ConfigError(f"--belief-file {given_file} is not the belief --policy {model} was trained "
                                  f"with (its run's {run.record_path} gives the SHA-256 of another file): pass "
                                  f"--belief-file {run.belief_path}, or --any-belief")
            return
        if "agent" not in trained:
            raise ConfigError(f"--policy {model} was trained with a belief read from a file ({run.record_path}): "
                              f"evaluate it without belief flags (its run's own), or pass --any-belief")
    elif sha256 is not None:
        raise ConfigError(f"--policy {model}: its run's {run.record_path} keeps no belief file to compare "
                          f"--belief-file {given_file} with (it was written before runs saved their belief): "
                          "evaluate it with the belief flags it names, or pass --any-belief")
    _check_same_request(model, run, trained, request)


def _check_same_request(model: Path, run: PolicyRun, trained, request: BeliefRequest) -> None:
    if not isinstance(trained, dict) or not {"agent", "data"} <= set(trained):
        raise ConfigError(f"--policy {model}: its run's {run.record_path} names its belief without the agent and its "
                          f"data (got {json.dumps(trained)[:200]}): mend or remove that file, or pass --any-belief")
    kept = " or without belief flags (its run's own)" if "sha256" in trained else ""
    trained = {"agent": trained["agent"], "data": trained["data"], "options": trained.get("options", {}),
               "houses": trained.get("houses")}
    given = request.record()
    if trained != given:
        def houses(belief):
            return f" and the houses {belief['houses']}" if belief["houses"] else ""

        raise ConfigError(
            f"--policy {model} was trained with the belief {trained['agent']!r} on {trained['data']} with options "
            f"{json.dumps(trained['options'])}{houses(trained)} ({run.record_path}), not {given['agent']!r} on "
            f"{given['data']} with {json.dumps(given['options'])}{houses(given)}: evaluate it with --belief "
            f"{trained['agent']} --belief-options '{json.dumps(trained['options'])}'"
            + (f" --belief-houses {trained['houses']}" if trained["houses"] else "") + f"{kept}, or pass --any-belief")
