"""A `roomenv policy train` run directory: what it refuses and what it reads back."""

from __future__ import annotations

import json

import pytest

from agents.policy_run import PolicyRun
from roomenv.errors import ConfigError


def test_a_new_run_needs_a_new_or_empty_directory(tmp_path):
    run = PolicyRun.new(tmp_path / "run")
    assert run.directory.is_dir() and run.model == tmp_path / "run" / "model.zip"
    run.write_record({"algo": "ppo", "env": {}})
    with pytest.raises(ConfigError, match="already holds files \\(training.json\\)"):
        PolicyRun.new(tmp_path / "run")
    (tmp_path / "file").write_text("")
    with pytest.raises(ConfigError, match="exists and is not a directory"):
        PolicyRun.new(tmp_path / "file")


def test_the_record_and_its_env_settings(tmp_path):
    run = PolicyRun(tmp_path)
    assert run.read_record() is None and run.env_settings() is None
    run.write_record({"algo": "ppo", "env": {"resolution": 32, "max_steps": 8, "visible_range": 3.0},
                      "belief": {"agent": "logreg"}})
    assert run.env_settings() == {"resolution": (32, 32), "max_steps": 8, "visible_range": 3.0, "belief": "logreg"}
    assert run.update_record(selection={"chosen": "x"})["selection"] == {"chosen": "x"}
    for env in ({"max_steps": "8"}, {"visible_range": "far"}, {"resolution": "big"}):   # not what train writes
        run.write_record({"algo": "ppo", "env": env})
        assert run.env_settings() is None
    run.record_path.write_text('["a list"]')
    with pytest.raises(ConfigError, match="is not a record roomenv policy train wrote"):
        run.read_record()
    run.record_path.write_text("{")
    with pytest.raises(ConfigError, match="cannot be read"):
        run.read_record()


def test_the_saved_belief_is_read_back_only_as_recorded(tmp_path):
    from agents.baselines import MajorityAgent
    from roomenv import labels

    run = PolicyRun(tmp_path)
    run.write_record({"algo": "ppo", "env": {}})
    with pytest.raises(ConfigError, match="records no saved belief"):
        run.load_belief()
    agent = MajorityAgent(labels.ROOM_LABELS, labels.vocabulary("nyuClass"), "nyuClass")
    sha = run.save_belief(agent)
    run.update_record(belief={"file": "belief.agent", "sha256": sha})
    loaded, read_sha = run.load_belief()
    assert type(loaded) is MajorityAgent and read_sha == sha
    run.belief_path.write_bytes(run.belief_path.read_bytes() + b"\0")
    with pytest.raises(ConfigError, match="is not the belief .* records"):
        run.load_belief()
    run.belief_path.unlink()
    with pytest.raises(ConfigError, match="belief.agent is missing"):
        run.load_belief()
    assert json.loads(run.record_path.read_text())["belief"]["sha256"] == sha
