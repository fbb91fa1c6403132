"""``roomenv policy``: train a PPO or RecurrentPPO policy for RoomClassifyActive-v0, and evaluate policies.

    roomenv policy train --out RUN                         # the defaults: docs/results.md's numbers
    roomenv policy eval --policy rotate,random-walk,answer-now,RUN/model.zip --split test --out DIR
    roomenv policy thresholds --policy RUN/model.zip --split val [--max-mean-steps 6.5] --out DIR
    roomenv policy compare A/results.json B/results.json [--reference rotate] [--format markdown|json|csv]

``policy eval`` of a run's model uses the run's own belief and env settings unless flags say otherwise.
"""

from __future__ import annotations

import json
from pathlib import Path

from agents.policies import POLICY_ENV, check_policy_name, make_policy
from agents.policy_run import PolicyRun
from agents.ppo import ALGOS, DEFAULT_MIRROR, DEFAULT_N_ENVS, DEFAULT_TIMESTEPS, TRAIN_STEP_COST, ppo_settings, train_ppo
from eval import arguments
from eval.answer_thresholds import (answer_probability_episodes, choose_threshold, plot_thresholds, point,
                                    threshold_curve, threshold_table)
from eval.environment import software_environment
from eval.output import atomic_write, prepare_dir
from eval.paired import pooled_policies
from eval.policy_belief import (add_belief_options, check_houses, evaluation_belief, requested_belief,
                                saved_belief)
from eval.policy_eval import (episode_plan, episode_summary, evaluate_policy, load_models, make_active_env,
                              plot_accuracy_vs_steps, plot_training, plot_trajectories, select_checkpoint)
from eval.policy_tables import add_paired, policy_csv, policy_rows, policy_table, read_policy_results
from roomenv.errors import ConfigError

MIRRORS = ("deeper-left", "none")


def add_parser(sub):
    policy = sub.add_parser("policy", help="active view selection: train and evaluate policies").add_subparsers(
        dest="action", required=True)
    add_train_parser(policy)
    add_eval_parser(policy)
    add_thresholds_parser(policy)
    compare = policy.add_parser("compare", help="pool several `policy eval` results.json files (e.g. samples of "
                                "start poses) and compare every policy with one on the same episodes")
    compare.add_argument("results", nargs="+", metavar="RESULTS_JSON",
                         help="results.json files of `roomenv policy eval`, each holding the same policies")
    compare.add_argument("--policy", help="comma-separated policies to pool, each in every file (default: "
                         "those of the first file)")
    compare.add_argument("--reference", help="the policy the others are compared with (default: the first)")
    compare.add_argument("--format", default="markdown", choices=["markdown", "json", "csv"],
                         help="output on stdout (default markdown)")
    compare.set_defaults(func=run_compare)


def add_train_parser(policy):
    train = policy.add_parser("train", help="train a PPO policy on the built-in train houses (or those of "
                              "--train-houses)")
    train.add_argument("--algo", default="ppo", choices=list(ALGOS),
                       help="ppo (SB3's PPO, an MLP policy) or recurrent-ppo (sb3-contrib's RecurrentPPO, "
                            "an LSTM policy)")
    train.add_argument("--timesteps", type=int, default=DEFAULT_TIMESTEPS,
                       help=f"environment steps (default {DEFAULT_TIMESTEPS:,}: under 30 minutes on 2 cores)")
    train.add_argument("--n-envs", type=int, default=DEFAULT_N_ENVS,
                       help=f"vectorised envs, one process each (default {DEFAULT_N_ENVS}); they share each "
                       "update's 1,024 steps, so more envs see more houses per update")
    train.add_argument("--seed", type=arguments.seed, default=0)
    train.add_argument("--step-cost", type=float, default=TRAIN_STEP_COST,
                       help=f"reward cost per step while training (default {TRAIN_STEP_COST}; evaluation uses the "
                       f"env's {POLICY_ENV['step_cost']})")
    train.add_argument("--train-houses", metavar="DIR",
                       help="train in every room of the houses in DIR (habitat layout, e.g. made by `roomenv houses "
                       "generate --seed 1000 --count 400 --out DIR`) instead of the built-in train split: houses "
                       "the belief has not seen; keep their seeds apart from the built-in val and test houses (24-39)")
    train.add_argument("--mirror", default=DEFAULT_MIRROR, choices=MIRRORS,
                       help="deeper-left (default): an episode whose first view is deeper on the right is seen "
                       "mirrored, so the policy's left turns toward the deeper side (the model acts in that frame "
                       "in evaluation too); none: every episode as it is")
    add_belief_options(train)
    add_env_options(train)
    train.add_argument("--select-on", default="none", choices=["none", "val"],
                       help="val: make the checkpoint with the best mean return on the val rooms model.zip "
                       "(default none: the final model)")
    train.add_argument("--out", required=True)
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(func=run_train)


def add_evaluation_options(parser, split: str):
    parser.add_argument("--split", default=split, choices=["train", "val", "test"])
    parser.add_argument("--starts", type=int, default=2, help="start poses per room (seeds SEED, SEED+1, ...)")
    parser.add_argument("--seed", type=arguments.seed, default=0)
    parser.add_argument("--rooms", type=int, metavar="N",
                        help="only the split's first N rooms (a quick check; default every room)")
    add_belief_options(parser)
    parser.add_argument("--any-belief", action="store_true",
                        help="evaluate a PPO model with the belief the flags give even where its run's training.json "
                        "names another (by default that is refused: the model learned to read its own)")
    add_env_options(parser)
    parser.add_argument("--out", required=True)
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def add_eval_parser(policy):
    ev = policy.add_parser("eval", help="evaluate policies on the same rooms and start poses")
    ev.add_argument("--policy", required=True,
                    help="comma-separated: answer-now, rotate, random-walk, greedy, or a PPO model's .zip")
    ev.add_argument("--answer-threshold", type=float, metavar="P",
                    help="PPO models answer as soon as their probability of answering reaches P (0 < P <= 1; "
                    "choose it on val with `policy thresholds`) instead of when answering is their most "
                    "probable action (default); PPO, not recurrent-ppo")
    add_evaluation_options(ev, "test")
    ev.set_defaults(func=run_eval)


def add_thresholds_parser(policy):
    sweep = policy.add_parser("thresholds", help="a PPO model's accuracy and mean steps for every answer "
                              "threshold (one pass), and the best within a step budget: choose it on val")
    sweep.add_argument("--policy", required=True, help="a PPO model's .zip")
    sweep.add_argument("--max-mean-steps", type=float, metavar="S",
                       help="choose the most accurate threshold at no more than S mean steps (e.g. 6.5, half "
                       "rotate's 13)")
    add_evaluation_options(sweep, "val")
    sweep.set_defaults(func=run_thresholds)


def add_env_options(parser):
    parser.add_argument("--resolution", type=int,
                        help=f"camera image size N x N (default {POLICY_ENV['resolution']}, or a model's run's); the "
                        "belief's views are rendered at it too")
    parser.add_argument("--max-steps", type=int,
                        help=f"steps before an episode is cut off (default {POLICY_ENV['max_steps']}, or a model's run's)")
    parser.add_argument("--visible-range", type=float, metavar="METRES",
                        help="objects count as seen only within this distance (a detector's range; default: any, or "
                        "a model's run's)")


def env_settings(args, trained: dict | None = None) -> dict:
    """The active env's settings from --resolution, --max-steps and --visible-range (checked here, in
    flag terms); a setting not given is ``trained``'s (a model's run env) or the default."""
    trained = trained or {}
    size = args.resolution if args.resolution is not None else trained.get("resolution", POLICY_ENV["resolution"])
    steps = args.max_steps if args.max_steps is not None else trained.get("max_steps", POLICY_ENV["max_steps"])
    seen_within = args.visible_range if args.visible_range is not None else trained.get("visible_range")
    if isinstance(size, (list, tuple)):
        size = size[0] if len(size) == 2 and size[0] == size[1] else size
    if not isinstance(size, (list, tuple)) and not 16 <= size <= 1024:
        raise ConfigError(f"--resolution must be within 16..1024, got {size}")
    if not 1 <= steps <= 1000:
        raise ConfigError(f"--max-steps must be within 1..1000, got {steps}")
    if seen_within is not None and not 0.1 <= seen_within <= 1000:
        raise ConfigError(f"--visible-range must be within 0.1..1000 metres, got {seen_within}")
    settings = {"resolution": size, "max_steps": steps}
    return settings if seen_within is None else {**settings, "visible_range": seen_within}


def check_train_args(args) -> dict:
    """The training env's houses (empty: the built-in train split), every flag checked before any work."""
    if args.timesteps < 1 or args.n_envs < 1:
        raise ConfigError(f"--timesteps and --n-envs must be positive, got {args.timesteps} and {args.n_envs}")
    ppo_settings(args.n_envs)  # refuses an --n-envs that does not divide the rollout before anything is written
    if not 0.0 <= args.step_cost <= 1.0:
        raise ConfigError(f"--step-cost must be within 0..1, got {args.step_cost}")
    houses = {} if args.train_houses is None else \
        check_houses("--train-houses", args.train_houses, "a policy trained in them")
    if args.belief_houses is not None and houses and \
            Path(args.belief_houses).resolve() == Path(houses["data_path"]).resolve():
        raise ConfigError(f"--train-houses and --belief-houses are both {houses['data_path']}: the policy would learn "
                          "when to trust a belief in the very rooms it was trained on; give each its own houses")
    return houses


def run_train(args):
    houses = check_train_args(args)
    loaded, _ = saved_belief(args)
    request = None if loaded is not None else requested_belief(args)
    settings = env_settings(args)
    run = PolicyRun.new(args.out)
    prepare_dir(run.directory)
    if loaded is not None:
        belief, record = loaded, {"loaded_from": str(Path(args.belief_file).resolve())}
        sha = run.copy_belief(args.belief_file)
    else:
        belief, record = request.fit(not args.quiet, settings), request.record()
        sha = run.save_belief(belief)
    record.update(file=run.belief_path.name, sha256=sha)
    mirror = None if args.mirror == "none" else args.mirror
    summary = train_ppo(belief, run, args.timesteps, args.n_envs, args.seed, "all" if houses else "train",
                        progress=not args.quiet, algo=args.algo, mirror=mirror, step_cost=args.step_cost,
                        **houses, **settings)
    summary = run.update_record(belief=record)
    last = summary["curve"][-1] if summary["curve"] else {}
    trained = summary.get("timesteps", args.timesteps)
    print(f"trained {ALGOS[args.algo][1]} for {trained:,} steps"
          + (f" (PPO trains whole rollouts; asked for {args.timesteps:,})" if trained != args.timesteps
             else "") + f": last {last.get('episodes', 0)} episodes' "
          f"mean return {last.get('mean_return', float('nan')):.3f}, length {last.get('mean_length', float('nan')):.1f}")
    if args.select_on != "none":
        selection = select_checkpoint(run, belief, args.select_on, progress=not args.quiet, **settings)
        run.update_record(selection=selection)
        chosen = next(r for r in selection["candidates"] if r["model"] == selection["chosen"])
        print(f"model.zip = {chosen['model']} (best mean return on the {args.select_on} rooms: {chosen['mean_return']:.3f}, "
              f"{100 * chosen['accuracy']:.1f}% at {chosen['mean_steps']:.2f} steps)")
    plot_training(summary["curve"], run.directory / "training.png")
    print(f"wrote {run.model}, {run.record_path}, {run.directory / 'training.png'}")


def run_eval(args):
    names = [n.strip() for n in args.policy.split(",") if n.strip()]
    if not names:
        raise ConfigError(f"--policy names no policy: {args.policy!r}")
    if len(set(names)) != len(names):
        raise ConfigError(f"--policy names a policy more than once: {names}")
    threshold = {}
    if args.answer_threshold is not None:
        if not 0 < args.answer_threshold <= 1:
            raise ConfigError(f"--answer-threshold must be within (0, 1], got {args.answer_threshold}")
        if not any(name.endswith(".zip") for name in names):
            raise ConfigError("--answer-threshold sets when a PPO model answers; --policy names no model's .zip")
        threshold = {"answer_threshold": args.answer_threshold}
    env, models, plan, config, out = evaluation_setup(args, names, ppo_only="--answer-threshold" if threshold else None)
    policies = {name: make_policy(name, env, **({"loaded": models[name], **threshold} if name in models else {}))
                for name in names}
    results = {"config": {**config, **threshold},
               "policies": {name: evaluate_policy(env, policy, plan, not args.quiet, name)
                            for name, policy in policies.items()},
               "environment": software_environment()}
    add_paired(results["policies"])
    paths = [plot_accuracy_vs_steps(results, out / "accuracy_vs_steps.png"),
             plot_trajectories(env, results, out / "trajectories.png")]
    env.close()
    table = policy_table(results)
    paths.insert(0, atomic_write(out / "results.md", table))
    paths.insert(0, atomic_write(out / "results.csv", policy_csv(results)))
    paths.insert(0, atomic_write(out / "results.json", json.dumps(results, indent=1, allow_nan=False) + "\n"))
    print(table)
    print("wrote " + ", ".join(str(p) for p in paths))


def evaluation_setup(args, names: list[str], ppo_only: str | None = None):
    """(the active env with its belief, {model name: its load_model}, the episode plan, results.json's
    config, the --out folder) for evaluating ``names``: every name checked, every model read and its
    run's belief compared before the belief is trained or the folder made. ``ppo_only``: what reads a
    PPO model's action probabilities, so refuses a RecurrentPPO model."""
    if not 1 <= args.starts <= 100:
        raise ConfigError(f"--starts must be within 1..100, got {args.starts}")
    if args.rooms is not None and args.rooms < 1:
        raise ConfigError(f"--rooms must be at least 1, got {args.rooms}")
    zips = [Path(name) for name in names if check_policy_name(name).endswith(".zip")]
    for path in zips:
        if not path.is_file():
            raise ConfigError(f"--policy {path}: no such PPO model file")
    belief, request, described = evaluation_belief(args, zips)
    models, wants_rgb = load_models(str(path) for path in zips)   # each zip read once
    for name, (model, _) in models.items():
        if ppo_only and type(model).__name__ != "PPO":
            raise ConfigError(f"--policy {name} is a {type(model).__name__} model: {ppo_only} read a PPO model's "
                              "action probabilities")
    trained = next((s for s in (PolicyRun.of_model(path).env_settings() for path in zips) if s), None)
    settings = env_settings(args, trained)
    out = prepare_dir(args.out)
    if belief is None:
        belief = request.fit(not args.quiet, settings)
    env = make_active_env(args.split, belief, rgb=wants_rgb, progress=not args.quiet, **settings)
    plan = episode_plan(env, args.starts, args.seed, args.rooms)
    config = {"split": args.split, "starts": args.starts, "seed": args.seed, **described, **settings,
              "n_rooms": len({index for index, _ in plan})}
    return env, models, plan, config, out


def run_thresholds(args):
    if not args.policy.endswith(".zip"):
        raise ConfigError(f"--policy must be one PPO model's .zip, got {args.policy!r}")
    if args.max_mean_steps is not None and not args.max_mean_steps > 0:
        raise ConfigError(f"--max-mean-steps must be positive, got {args.max_mean_steps}")
    env, models, plan, config, out = evaluation_setup(args, [args.policy], ppo_only="answer thresholds")
    episodes = answer_probability_episodes(env, args.policy, plan, loaded=models[args.policy], progress=not args.quiet)
    env.close()
    curve = threshold_curve(episodes)
    chosen = None if args.max_mean_steps is None else choose_threshold(curve, args.max_mean_steps)
    written = {"config": {**config, "policy": args.policy, "max_mean_steps": args.max_mean_steps},
               "own": point(episodes, None), "curve": curve, "chosen": chosen, "episodes": episodes,
               "environment": software_environment()}
    table = threshold_table(written)
    paths = [atomic_write(out / "thresholds.json", json.dumps(written, indent=1, allow_nan=False) + "\n"),
             atomic_write(out / "thresholds.md", table), plot_thresholds(written, out / "thresholds.png")]
    print(table)
    print("wrote " + ", ".join(str(p) for p in paths))


def run_compare(args):
    resolved = [Path(path).resolve() for path in args.results]
    twice = sorted({str(p) for p in resolved if resolved.count(p) > 1})
    if twice:
        raise ConfigError(f"{twice[0]} is given {resolved.count(Path(twice[0]))} times: pooling it again would count "
                          "its episodes twice")
    results = [read_policy_results(Path(path)) for path in args.results]
    names = None if args.policy is None else [n.strip() for n in args.policy.split(",") if n.strip()]
    if names is not None and (not names or len(set(names)) != len(names)):
        raise ConfigError(f"--policy must name each policy once: {args.policy!r}")
    pooled = pooled_policies(results, names)
    reference = args.reference or next(iter(pooled))
    if reference not in pooled:
        raise ConfigError(f"--reference {reference!r} is not among the pooled policies: {', '.join(pooled)}")
    rows = {name: {**episode_summary(pooled[name]), "episodes": pooled[name]}
            for name in [reference, *(n for n in pooled if n != reference)]}
    add_paired(rows)
    compared = {"files": args.results, "policies": {name: {k: v for k, v in row.items() if k != "episodes"}
                                                    for name, row in rows.items()}}
    if args.format == "json":
        print(json.dumps(compared, indent=1))
    elif args.format == "csv":
        print(policy_csv(compared), end="")
    else:
        print(f"{len(args.results)} results files pooled, paired against `{reference}`\n")
        print("\n".join(policy_rows(compared["policies"])))
