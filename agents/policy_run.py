"""A run directory of ``roomenv policy train``: the one place that names and reads its files.

    RUN/model.zip                 the trained model (SB3's zip; with --select-on val the chosen checkpoint)
    RUN/final_model.zip           the final model, where a checkpoint was chosen instead
    RUN/checkpoint_<steps>_steps.zip
    RUN/training.json             the run's record: algorithm, settings, env, belief, training curve
    RUN/belief.agent              the belief the model was trained with (its SHA-256 is in training.json)
    RUN/monitor_<i>.monitor.csv   SB3's per-env episode log, from which the curve is drawn
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from agents.base import Agent
from agents.policies import POLICY_ENV
from roomenv.errors import ConfigError
from roomenv.options import resolution

MODEL, FINAL_MODEL, RECORD, BELIEF = "model.zip", "final_model.zip", "training.json", "belief.agent"
CHECKPOINT_PREFIX = "checkpoint"


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class PolicyRun:
    """``PolicyRun(directory)`` for an existing run; :meth:`new` starts one in a new or empty
    directory; :meth:`of_model` is the run a model's zip lies in."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)

    @classmethod
    def new(cls, directory: str | Path) -> "PolicyRun":
        """A run in ``directory``, which must be new or empty, so that no run's model, record and belief
        are mixed with another's."""
        directory = Path(directory)
        if directory.exists() and not directory.is_dir():
            raise ConfigError(f"--out {directory} exists and is not a directory")
        if directory.is_dir() and any(directory.iterdir()):
            held = sorted(p.name for p in directory.iterdir())
            raise ConfigError(f"--out {directory} already holds files ({', '.join(held[:4])}"
                              f"{', ...' if len(held) > 4 else ''}): a run writes into a new or empty directory, so "
                              "that no run's model, record and belief are mixed with another's")
        directory.mkdir(parents=True, exist_ok=True)
        return cls(directory)

    @classmethod
    def of_model(cls, model: str | Path) -> "PolicyRun":
        return cls(Path(model).parent)

    @property
    def model(self) -> Path:
        return self.directory / MODEL

    @property
    def final_model(self) -> Path:
        return self.directory / FINAL_MODEL

    @property
    def record_path(self) -> Path:
        return self.directory / RECORD

    @property
    def belief_path(self) -> Path:
        return self.directory / BELIEF

    def checkpoints(self) -> list[Path]:
        """The checkpoints SB3 saved along the way, in the order of their steps."""
        found = self.directory.glob(f"{CHECKPOINT_PREFIX}_*_steps.zip")
        return sorted(found, key=lambda p: int(p.stem.split("_")[1]))

    def monitor(self, env_index: int) -> Path:
        return self.directory / f"monitor_{env_index}"

    def monitor_files(self, n_envs: int) -> list[Path]:
        return [path for i in range(n_envs) if (path := Path(f"{self.monitor(i)}.monitor.csv")).is_file()]

    # ------------------------------------------------------------------ the record
    def write_record(self, record: dict) -> Path:
        self.record_path.write_text(json.dumps(record, indent=1) + "\n")
        return self.record_path

    def update_record(self, **entries) -> dict:
        record = {**(self.read_record() or {}), **entries}
        self.write_record(record)
        return record

    def read_record(self) -> dict | None:
        """training.json, or None where the run has none (a model copied on its own); an error naming
        the file where it cannot be read or is not a record ``policy train`` wrote (a JSON object with
        ``algo`` and ``env``)."""
        if not self.record_path.is_file():
            return None
        try:
            record = json.loads(self.record_path.read_text())
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as error:
            raise ConfigError(f"{self.record_path} cannot be read ({error}), so how its model was trained is "
                              "unknown: mend or remove that file, or pass --any-belief") from None
        if not isinstance(record, dict) or not {"algo", "env"} <= set(record):
            raise ConfigError(f"{self.record_path} is not a record roomenv policy train wrote (a JSON object with "
                              "'algo' and 'env'), so how its model was trained is unknown: mend or remove that "
                              "file, or pass --any-belief")
        return record

    def env_settings(self) -> dict | None:
        """The env settings the model was trained with (resolution as (width, height), max_steps,
        visible_range) and its belief's agent (None where the record does not say); None without a
        readable record."""
        try:
            record = self.read_record()
        except ConfigError:
            return None
        if record is None:
            return None
        env = record.get("env", {}) if isinstance(record.get("env"), dict) else {}
        try:
            size = resolution(env.get("resolution", POLICY_ENV["resolution"]))
        except ConfigError:
            return None
        steps, seen_within = env.get("max_steps", POLICY_ENV["max_steps"]), env.get("visible_range")
        if isinstance(steps, bool) or not isinstance(steps, int) or not (
                seen_within is None or (isinstance(seen_within, (int, float)) and not isinstance(seen_within, bool))):
            return None   # not what policy train writes: read as no record
        belief = record.get("belief")
        return {"resolution": size, "max_steps": steps, "visible_range": seen_within,
                "belief": belief.get("agent") if isinstance(belief, dict) else None}

    # ------------------------------------------------------------------ the belief
    def save_belief(self, agent) -> str:
        """Save the run's belief; its file's SHA-256."""
        agent.save(self.belief_path)
        return file_sha256(self.belief_path)

    def copy_belief(self, file: str | Path) -> str:
        """Keep the very bytes of a belief file given (so their SHA-256 is the run's); that SHA-256."""
        if not (self.belief_path.exists() and self.belief_path.samefile(file)):
            shutil.copyfile(file, self.belief_path)
        return file_sha256(self.belief_path)

    def belief_sha256(self) -> str | None:
        """The SHA-256 of the belief the record says the model was trained with (None: not recorded)."""
        record = self.read_record()
        belief = (record or {}).get("belief")
        return belief.get("sha256") if isinstance(belief, dict) else None

    def load_belief(self):
        """(the belief the model was trained with, its SHA-256): ``belief.agent``, checked against the
        record's SHA-256 byte for byte."""
        expected = self.belief_sha256()
        if expected is None:
            raise ConfigError(f"{self.record_path} records no saved belief (a run from before runs saved theirs): "
                              "evaluate its model with the belief flags its record names")
        if not self.belief_path.is_file():
            raise ConfigError(f"{self.belief_path} is missing: its model's belief cannot be read back; copy the "
                              "run's belief.agent there, or give --belief-file")
        actual = file_sha256(self.belief_path)
        if actual != expected:
            raise ConfigError(f"{self.belief_path} is not the belief {self.record_path} records (SHA-256 {actual[:12]}"
                              f"... against {expected[:12]}...): the file was changed after training")
        return Agent.load(self.belief_path), actual
