"""How much can a policy that turns in place gain by choosing when to answer? (eval/stopping_rules.py)

    python scripts/stopping_analysis.py                    # 77 val / 75 test rooms x 6 starts (seeds 10-15)
    python scripts/stopping_analysis.py --starts 2 --seed 0 --costs 0.005,0.01

Prints Markdown: the belief's accuracy after t turns in each split, then a learned stopping rule's
accuracy and mean steps (the answer counts as a step, as in the env) when it is fitted on val and
applied to test, fitted on half the rooms of a split and applied to the other half (2 folds by
room), and fitted and applied on the same episodes (in-sample: not a result, the size of the noise).
The belief is a logistic regression on partial views of the train rooms (the rule reads labels only).
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from eval.stopping_rules import DIRECTIONS  # noqa: E402  (after the repository root is on the path)


def positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"a positive whole number, got {text!r}")
    return int(text)


def step_costs(text: str) -> list[float]:
    try:
        costs = [float(c) for c in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"step costs are numbers separated by commas, got {text!r}") from None
    if any(not c >= 0 for c in costs):
        raise argparse.ArgumentTypeError(f"step costs must be >= 0, got {text!r}")
    return costs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=positive, default=6, help="start poses per room (default 6)")
    parser.add_argument("--seed", type=int, default=10, help="first reset seed (default 10)")
    parser.add_argument("--direction", default="deeper", choices=DIRECTIONS,
                        help="turn left, or toward the deeper half of the first view (default)")
    parser.add_argument("--costs", type=step_costs, default="0.004,0.01,0.015",
                        help="step costs of the rule (comma-separated; default 0.004,0.01,0.015)")
    args = parser.parse_args(argv)
    costs = args.costs

    from eval.policy_eval import episode_plan, fit_belief_agent, make_active_env
    from eval.stopping_rules import StoppingRule, belief_steps, record_turns, score_stops

    agent = fit_belief_agent("logreg", progress=False)
    steps = {}
    for split in ("val", "test"):
        env = make_active_env(split, agent, progress=False)
        plan = episode_plan(env, args.starts, args.seed)
        n_rooms = len(env.unwrapped.records)
        steps[split] = (*belief_steps(record_turns(env, plan), agent, args.direction), np.arange(len(plan)) % n_rooms)
        env.close()

    turns = steps["val"][1].shape[1]
    print(f"Belief accuracy after t turns ({args.direction}, {args.starts} starts from seed {args.seed}):\n")
    print("| split | " + " | ".join(str(t) for t in range(turns)) + " |")
    print("|---|" + "---|" * turns)
    for split, (_, correct, _) in steps.items():
        print(f"| {split} ({len(correct)} episodes) | " + " | ".join(f"{100 * a:.1f}" for a in correct.mean(0)) + " |")

    def cell(stops, correct):
        accuracy, mean_steps = score_stops(stops, correct)
        return f"{100 * accuracy:.1f}% at {mean_steps:.2f}"

    def row(fit, apply, cost):
        return cell(StoppingRule(cost).fit(fit[0], fit[1]).stop_turns(apply[0]), apply[1])

    def by_room(split, cost):
        X, correct, room = steps[split]
        stops = np.zeros(len(X), dtype=int)
        for fold in (0, 1):
            held = room % 2 == fold
            stops[held] = StoppingRule(cost).fit(X[~held], correct[~held]).stop_turns(X[held])
        return cell(stops, correct)

    print("\nA learned stopping rule (accuracy at mean steps; a full turn answers after "
          f"{turns - 1} turns: val {100 * steps['val'][1][:, -1].mean():.1f}%, "
          f"test {100 * steps['test'][1][:, -1].mean():.1f}%):\n")
    print("| step cost | val -> test | val, 2 folds by room | test, 2 folds by room | in-sample val | in-sample test |")
    print("|---|---|---|---|---|---|")
    for cost in costs:
        print(f"| {cost} | {row(steps['val'], steps['test'], cost)} | {by_room('val', cost)} | "
              f"{by_room('test', cost)} | {row(steps['val'], steps['val'], cost)} | "
              f"{row(steps['test'], steps['test'], cost)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
