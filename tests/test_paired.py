"""Paired comparisons of policies on the same episodes (eval/paired.py, `roomenv policy compare`)."""

import json

import pytest

from eval.cli import main
from eval.paired import paired_comparison, pooled_policies
from roomenv.errors import ConfigError


def episodes(correct, seed=0, steps=13):
    return [{"scene_id": "house", "room_id": i, "seed": seed, "correct": bool(c), "steps": steps,
             "return": float(c) - 0.01 * steps} for i, c in enumerate(correct)]


def test_paired_comparison_counts_the_episodes_each_alone_gets_right():
    compared = paired_comparison(episodes([1, 1, 0, 0, 1, 0]), episodes([1, 0, 1, 0, 0, 0]))
    assert compared["right_alone"] == 2 and compared["reference_right_alone"] == 1
    assert compared["difference"] == pytest.approx(1 / 6) and compared["n_episodes"] == 6
    # differences 0, 1, -1, 0, 1, 0: sample variance 0.5667, standard error sqrt(0.5667 / 6)
    assert compared["standard_error"] == pytest.approx((17 / 30 / 6) ** 0.5)
    assert paired_comparison(episodes([1, 0]), episodes([1, 0]))["standard_error"] == 0.0
    with pytest.raises(ConfigError, match="needs the same episodes for both policies, got 2 and 3"):
        paired_comparison(episodes([1, 0]), episodes([1, 0, 1]))
    with pytest.raises(ConfigError, match="episode 0 differs between the two policies"):
        paired_comparison(episodes([1]), episodes([1], seed=5))


def test_pooled_policies_needs_every_policy_in_every_file():
    first = {"policies": {"rotate": {"episodes": episodes([1])}, "ppo": {"episodes": episodes([0])}}}
    second = {"policies": {"rotate": {"episodes": episodes([0], seed=1)}}}
    assert pooled_policies([first, first])["ppo"] == episodes([0]) * 2
    assert list(pooled_policies([first, second], ["rotate"])) == ["rotate"]
    with pytest.raises(ConfigError, match="results file 2 has no policy 'ppo' \\(it holds rotate\\)"):
        pooled_policies([first, second])


def write(path, policies):
    path.write_text(json.dumps({"policies": {name: {"episodes": rows} for name, rows in policies.items()}}))
    return str(path)


def test_policy_compare_cli_pools_files_and_names_bad_ones(tmp_path, capsys):
    a = write(tmp_path / "a.json", {"rotate": episodes([1, 1, 0, 0]), "ppo": episodes([1, 0, 1, 1], steps=6)})
    b = write(tmp_path / "b.json", {"ppo": episodes([0, 1], seed=1, steps=5), "rotate": episodes([0, 0], seed=1)})
    assert main(["policy", "compare", a, b]) == 0
    table = capsys.readouterr().out
    assert "| rotate | 33.3% | 13.00 | 0.203 | 6 |  |" in table
    # ppo: 4 of 6 right (66.7%), alone in 3 episodes, rotate alone in 1: +33.3 points
    assert "| ppo | 66.7% | 5.67 | 0.610 | 6 | +33.3 ± " in table and "(3 / 1) |" in table
    assert main(["policy", "compare", a, b, "--reference", "ppo", "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("policy,accuracy,mean_steps") and lines[1].startswith("ppo,") and lines[2].endswith(",1,3")
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "empty.json").write_text(json.dumps({"policies": {}}))
    (tmp_path / "short.json").write_text(json.dumps({"policies": {"rotate": {"episodes": [{"correct": True}]}}}))
    for args, message in [([a, str(tmp_path / "bad.json")], f"{tmp_path / 'bad.json'}: not a JSON file"),
                          ([str(tmp_path / "empty.json")], "not a results.json of `roomenv policy eval`"),
                          ([str(tmp_path / "short.json")], "policy 'rotate', episode 0: needs correct, steps and return"),
                          # an episode that does not say which it is would be paired by its place in the list
                          ([write(tmp_path / "anonymous.json", {"rotate": [{"correct": True, "steps": 13, "return": 0.87}]})],
                           "episode 0: needs correct, steps and return, and scene_id, room_id, seed (which episode it is"),
                          ([write(tmp_path / "odd.json", {"rotate": [{**episodes([1])[0], "steps": "13"}]})],
                           "policy 'rotate', episode 0: correct must be true or false, steps a finite number >= 0 and return a finite number"),
                          ([str(tmp_path / "none.json")], f"{tmp_path / 'none.json'}: No such file or directory"),
                          ([a, "--reference", "greedy"], "--reference 'greedy' is not among the pooled policies: rotate, ppo"),
                          ([a, "--policy", "rotate,rotate"], "--policy must name each policy once"),
                          ([a, "--policy", "greedy"], "results file 1 has no policy 'greedy'")]:
        assert main(["policy", "compare", *args]) == 1
        assert message in capsys.readouterr().err


def test_a_single_pair_and_two_pairs_have_their_exact_standard_errors():
    """Worked by hand: one pair has no spread to estimate, so its standard error is 0 (not an error,
    and not NaN, which JSON cannot carry); two pairs differing by 1 and 0 have mean 0.5, sample
    variance ((0.5)^2 + (0.5)^2) / 1 = 0.5 and standard error sqrt(0.5 / 2) = 0.5."""
    one = paired_comparison(episodes([1]), episodes([0]))
    assert (one["difference"], one["standard_error"], one["n_episodes"]) == (1.0, 0.0, 1)
    assert (one["right_alone"], one["reference_right_alone"]) == (1, 0)
    two = paired_comparison(episodes([1, 0]), episodes([0, 0]))
    assert two["difference"] == 0.5 and two["standard_error"] == pytest.approx(0.5)
