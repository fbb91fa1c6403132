"""``roomenv policy``: train a PPO or RecurrentPPO policy for RoomClassifyActive-v0, and evaluate policies.

    roomenv policy train --algo ppo|recurrent-ppo --timesteps N --out DIR [--n-envs 2] [--seed 0]
        [--resolution 128] [--max-steps 20] [--visible-range METRES]
    roomenv policy eval --policy rotate,random-walk,answer-now,greedy,DIR/model.zip --split test --out DIR
    roomenv policy compare A/results.json B/results.json [--reference rotate] [--format markdown|json|csv]
    roomenv policy thresholds --policy DIR/model.zip --split val [--max-mean-steps 6.5] --out DIR
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import math
import shutil
from pathlib import Path

from eval import arguments
from eval.paired import EPISODE_KEY
from roomenv.errors import ConfigError


def add_parser(sub):
    policy = sub.add_parser("policy", help="active view selection: train and evaluate policies").add_subparsers(
        dest="action", required=True)
    train = policy.add_parser("train", help="train a PPO policy on the built-in train houses (or those of --train-houses)")
    from agents.ppo import ALGOS, DEFAULT_TIMESTEPS, LR_DECAYS, TRAIN_STEP_COST
    from agents.ppo_features import MIRROR_MODES

    train.add_argument("--algo", default="ppo", choices=list(ALGOS),
                       help="ppo (SB3's PPO, an MLP policy) or recurrent-ppo (sb3-contrib's RecurrentPPO, "
                            "an LSTM policy)")
    from eval.policy_eval import BELIEF_FOLDS

    train.add_argument("--timesteps", type=int, default=DEFAULT_TIMESTEPS,
                       help=f"environment steps (default {DEFAULT_TIMESTEPS:,}: under 30 minutes on 2 cores)")
    train.add_argument("--n-envs", type=int, default=2, help="vectorised envs, one process each (default 2); "
                       "they share each update's 1,024 steps, so more envs see more houses per update")
    train.add_argument("--seed", type=arguments.seed, default=0)
    train.add_argument("--step-cost", type=float, default=TRAIN_STEP_COST,
                       help=f"reward cost per step while training (default {TRAIN_STEP_COST}; evaluation uses the env's)")
    train.add_argument("--lr-decay", default=LR_DECAYS[0], choices=LR_DECAYS,
                       help="constant (default) or linear: learning rate and clip range decay linearly to 0 over "
                            "the run, as habitat-lab's PPO does, so the final model is where training settled")
    train.add_argument("--split", default="train", choices=["train", "val", "test"])
    train.add_argument("--train-houses", metavar="DIR",
                       help="train in every room of the houses in DIR (habitat layout, e.g. made by `roomenv houses "
                       "generate --seed 1000 --count 400 --out DIR`) instead of the built-in --split: houses the "
                       "belief (trained on the built-in train split) has not seen, where it is as often right as "
                       "in new houses; keep their seeds apart from the built-in val and test houses (24-39)")
    train.add_argument("--rgb-size", type=int, help="also feed the policy the view downscaled to N x N (N >= 36)")
    train.add_argument("--no-depth", action="store_true", help="do not feed the policy depth strips")
    train.add_argument("--mirror", choices=MIRROR_MODES,
                       help="episodes seen in a mirror (the policy's depth strips, view and turns mirrored left "
                            "to right): random (half of them, an augmentation) or deeper-left (those whose first "
                            "view is deeper on the right, so the policy's left turns toward the deeper side; the "
                            "model acts in that frame in evaluation too)")
    add_belief_options(train)
    add_env_options(train)
    train.add_argument("--belief-folds", type=int, default=BELIEF_FOLDS,
                       help="K > 1 with --split train (the belief's own rooms): each training house's belief is "
                       "trained on the other houses' K folds, as often right as in new houses; "
                       f"1: one belief trained on every training room (default {BELIEF_FOLDS}: it did better on val)")
    train.add_argument("--select-on", default="none", choices=["none", "val"],
                       help="val: make the checkpoint with the best mean return on the val rooms model.zip "
                       "(default none: the final model)")
    train.add_argument("--out", required=True)
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(func=run_train)

    ev = policy.add_parser("eval", help="evaluate policies on the same rooms and start poses")
    ev.add_argument("--policy", required=True,
                    help="comma-separated: answer-now, rotate, random-walk, greedy, or a PPO model's .zip")
    ev.add_argument("--split", default="test", choices=["train", "val", "test"])
    ev.add_argument("--starts", type=int, default=2, help="start poses per room (seeds SEED, SEED+1, ...)")
    ev.add_argument("--seed", type=arguments.seed, default=0)
    ev.add_argument("--rooms", type=int, metavar="N",
                    help="only the split's first N rooms (a quick check; default every room)")
    add_belief_options(ev)
    ev.add_argument("--any-belief", action="store_true",
                    help="evaluate a PPO model with this belief even where its run's training.json names another "
                         "(by default that is refused: the model learned to read the belief it was trained with)")
    ev.add_argument("--answer-threshold", type=float, metavar="P",
                    help="PPO models answer as soon as their probability of answering reaches P (0 < P <= 1; "
                    "choose it on val with `policy thresholds`) instead of when answering is their most "
                    "probable action (default); PPO, not recurrent-ppo")
    add_env_options(ev)
    ev.add_argument("--out", required=True)
    ev.add_argument("--quiet", action="store_true", help="no progress bars")
    ev.set_defaults(func=run_eval)

    sweep = policy.add_parser("thresholds", help="a PPO model's accuracy and mean steps for every answer "
                              "threshold (one pass), and the best within a step budget: choose it on val")
    sweep.add_argument("--policy", required=True, help="a PPO model's .zip")
    sweep.add_argument("--split", default="val", choices=["train", "val", "test"])
    sweep.add_argument("--starts", type=int, default=2, help="start poses per room (seeds SEED, SEED+1, ...)")
    sweep.add_argument("--seed", type=arguments.seed, default=0)
    sweep.add_argument("--rooms", type=int, metavar="N", help="only the split's first N rooms")
    sweep.add_argument("--max-mean-steps", type=float, metavar="S",
                       help="choose the most accurate threshold at no more than S mean steps (e.g. 6.5, half "
                       "rotate's 13)")
    add_belief_options(sweep)
    sweep.add_argument("--any-belief", action="store_true",
                       help="use this belief even where the model's training.json names another")
    add_env_options(sweep)
    sweep.add_argument("--out", required=True)
    sweep.add_argument("--quiet", action="store_true", help="no progress bars")
    sweep.set_defaults(func=run_thresholds)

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


def add_belief_options(parser):
    from eval.policy_eval import BELIEF_DATA, DEFAULT_BELIEF

    parser.add_argument("--belief", default=DEFAULT_BELIEF[0],
                        help=f"the belief's agent, trained on the train split (default {DEFAULT_BELIEF[0]})")
    parser.add_argument("--belief-data", default=BELIEF_DATA[0], choices=BELIEF_DATA,
                        help="what the belief is trained on: views (what a turn in place shows, step by step, from "
                        "3 start poses per training room; default) or rooms (whole rooms' objects)")
    parser.add_argument("--belief-options", type=json_object, default={}, metavar="JSON",
                        help='options of the belief\'s agent, e.g. \'{"C": 0.3}\' (an agent that reads depth, such as '
                        "fused, sums its scores over the views seen)")
    parser.add_argument("--belief-houses", metavar="DIR",
                        help="train the belief on the rooms of these houses too (Matterport3D layout, e.g. from "
                        "`roomenv houses generate`; no built-in val or test house), besides the train split's")
    parser.add_argument("--belief-file", metavar="FILE",
                        help=f"the belief saved in FILE (the {BELIEF_FILE} that `policy train` writes beside its "
                        "model) instead of one trained now, which skips the fit (20-25 min with --belief-houses); "
                        "--belief, --belief-data, --belief-options and --belief-houses then do not apply")


#: the file ``policy train`` saves its belief in, beside the model (``--belief-file`` reads it back)
BELIEF_FILE = "belief.agent"


def saved_belief(args):
    """(the belief agent saved in --belief-file, the file's SHA-256), or (None, None) without it;
    checked and read before any work. The flags that say how to train a belief are refused with it."""
    from agents.base import Agent
    from eval.policy_eval import BELIEF_DATA, DEFAULT_BELIEF

    if args.belief_file is None:
        return None, None
    given = [flag for flag, value, default in (
        ("--belief", args.belief, DEFAULT_BELIEF[0]), ("--belief-data", args.belief_data, BELIEF_DATA[0]),
        ("--belief-options", args.belief_options, {}), ("--belief-houses", args.belief_houses, None),
        ("--belief-folds", getattr(args, "belief_folds", 1), 1)) if value != default]
    if given:
        raise ConfigError(f"--belief-file {args.belief_file} is a belief already trained; {', '.join(given)} "
                          "say how to train one: drop them")
    # Agent.load names a missing or foreign file; RoomBelief, another label space
    return Agent.load(args.belief_file), file_sha256(Path(args.belief_file))


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def json_object(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not JSON: {error}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object, got {text}")
    return value


def add_env_options(parser):
    from agents.policies import POLICY_ENV

    parser.add_argument("--resolution", type=int, default=POLICY_ENV["resolution"],
                        help=f"camera image size N x N (default {POLICY_ENV['resolution']}); the belief's views "
                        "are rendered at it too")
    parser.add_argument("--max-steps", type=int, default=POLICY_ENV["max_steps"],
                        help=f"steps before an episode is cut off (default {POLICY_ENV['max_steps']})")
    parser.add_argument("--visible-range", type=float, metavar="METRES",
                        help="objects count as seen only within this distance (a detector's range; default: any)")


def env_settings(args) -> dict:
    """The active env's settings from --resolution, --max-steps and --visible-range (checked here, in
    flag terms)."""
    if not 16 <= args.resolution <= 1024:
        raise ConfigError(f"--resolution must be within 16..1024, got {args.resolution}")
    if not 1 <= args.max_steps <= 1000:
        raise ConfigError(f"--max-steps must be within 1..1000, got {args.max_steps}")
    if args.visible_range is not None and not 0.1 <= args.visible_range <= 1000:
        raise ConfigError(f"--visible-range must be within 0.1..1000 metres, got {args.visible_range}")
    settings = {"resolution": args.resolution, "max_steps": args.max_steps}
    return settings if args.visible_range is None else {**settings, "visible_range": args.visible_range}


def training_houses(args) -> dict:
    """The training env's source for --train-houses (empty without it), checked before any work."""
    if args.train_houses is None:
        return {}
    if args.split != "train":
        raise ConfigError(f"--train-houses takes the place of --split: drop --split {args.split}")
    if args.belief_folds > 1:
        raise ConfigError(f"--belief-folds {args.belief_folds} holds the belief's own training houses out; the "
                          f"houses of --train-houses {args.train_houses} are not the belief's, so there is nothing "
                          "to hold out")
    return check_houses("--train-houses", args.train_houses, "a policy trained in them")


def belief_houses(args) -> str | None:
    """--belief-houses as an absolute path (None without it), checked before any work."""
    if args.belief_houses is None:
        return None
    if getattr(args, "belief_folds", 1) > 1:
        raise ConfigError(f"--belief-folds {args.belief_folds} holds the train split's houses out of the belief; "
                          "it cannot be combined with --belief-houses")
    return check_houses("--belief-houses", args.belief_houses, "a belief trained on them")["data_path"]


def check_houses(flag: str, directory: str, trained: str) -> dict:
    """The env source of the houses in ``directory`` (``flag``'s value): every house read now, so a
    malformed one is named before any work, and no built-in val or test house among them."""
    import gymnasium as gym

    from eval.policy_eval import ENV_ID, house_source
    from roomenv.scene.builtin import house_dir, split_seeds
    from roomenv.scene.mp3d import find_scenes

    names = {scene.name for scene in find_scenes(directory)}   # names a missing or empty directory
    evaluated = sorted(names & {house_dir(seed).name for seed in split_seeds("val") + split_seeds("test")})
    if evaluated:
        raise ConfigError(f"{flag} {directory} holds built-in val or test houses ({', '.join(evaluated)}): "
                          f"{trained} would be evaluated on the rooms it learned from")
    houses = house_source(directory)
    gym.make(ENV_ID, split="all", progress=False, **houses).close()
    return houses


def run_train(args):
    from agents.ppo import ALGOS, check_mirror, ppo_settings, train_ppo
    from eval.output import prepare_dir
    from eval.policy_eval import cross_fit_beliefs, fit_belief_agent, plot_training

    if args.timesteps < 1 or args.n_envs < 1:
        raise ConfigError(f"--timesteps and --n-envs must be positive, got {args.timesteps} and {args.n_envs}")
    ppo_settings(args.n_envs)  # refuses an --n-envs that does not divide the rollout before anything is written
    check_mirror(args.mirror, depth=not args.no_depth)
    if not 0.0 <= args.step_cost <= 1.0:
        raise ConfigError(f"--step-cost must be within 0..1, got {args.step_cost}")
    if args.belief_folds < 1:
        raise ConfigError(f"--belief-folds must be at least 1, got {args.belief_folds}")
    if args.belief_folds > 1 and args.split != "train":
        raise ConfigError(f"--belief-folds {args.belief_folds} holds the belief's own training houses out; the "
                          f"belief is trained on the train split, so --split {args.split} has nothing to hold out")
    houses = training_houses(args)
    loaded, _ = saved_belief(args)
    extra = belief_houses(args)
    if extra is not None and houses.get("data_path") == extra:
        raise ConfigError(f"--train-houses and --belief-houses are both {extra}: the policy would learn when to "
                          "trust a belief in the very rooms it was trained on; give each its own houses")
    if args.rgb_size is not None and not 36 <= args.rgb_size <= 256:
        raise ConfigError(f"--rgb-size must be within 36..256 (SB3's CNN needs 36 pixels), got {args.rgb_size}")
    settings = env_settings(args)
    if Path(args.out).is_dir() and any(Path(args.out).iterdir()):
        held = sorted(p.name for p in Path(args.out).iterdir())
        raise ConfigError(f"--out {args.out} already holds files ({', '.join(held[:4])}{', ...' if len(held) > 4 else ''}): "
                          "a run writes into a new or empty directory, so that no run's model, record and belief "
                          "are mixed with another's")
    out = prepare_dir(args.out)
    held_out, saved = None, out / BELIEF_FILE   # policy eval --belief-file reads it back, instead of a second fit
    if loaded is not None:
        belief, record = loaded, {"loaded_from": str(Path(args.belief_file).resolve())}
        if not (saved.exists() and saved.samefile(args.belief_file)):
            shutil.copyfile(args.belief_file, saved)   # the very bytes given, so their SHA-256 is the run's
    else:
        if args.belief_folds > 1:   # the belief trained on every room is saved (evaluation's); folds only train
            belief, held_out = cross_fit_beliefs(args.belief, "train", args.belief_data, args.belief_folds,
                                                 not args.quiet, view_env=settings, **args.belief_options)
        else:
            belief = fit_belief_agent(args.belief, data=args.belief_data, progress=not args.quiet, view_env=settings,
                                      houses=extra, **args.belief_options)
        record = {"agent": args.belief, "data": args.belief_data, "folds": args.belief_folds,
                  "options": args.belief_options, "houses": extra}
        belief.save(saved)
    record.update(file=BELIEF_FILE, sha256=file_sha256(saved))
    summary = train_ppo(belief, out, args.timesteps, args.n_envs, args.seed, "all" if houses else args.split,
                        depth=not args.no_depth, rgb_size=args.rgb_size, progress=not args.quiet, held_out=held_out,
                        algo=args.algo, mirror=args.mirror, lr_decay=args.lr_decay, step_cost=args.step_cost,
                        **houses, **settings)
    summary["belief"] = record
    last = summary["curve"][-1] if summary["curve"] else {}
    trained = summary.get("timesteps", args.timesteps)
    print(f"trained {ALGOS[args.algo][1]} for {trained:,} steps"
          + (f" (PPO trains whole rollouts; asked for {args.timesteps:,})" if trained != args.timesteps
             else "") + f": last {last.get('episodes', 0)} episodes' "
          f"mean return {last.get('mean_return', float('nan')):.3f}, length {last.get('mean_length', float('nan')):.1f}")
    if args.select_on != "none":
        from eval.policy_eval import select_checkpoint

        summary["selection"] = select_checkpoint(out, belief, args.select_on, progress=not args.quiet, **settings)
        chosen = next(r for r in summary["selection"]["candidates"] if r["model"] == summary["selection"]["chosen"])
        print(f"model.zip = {chosen['model']} (best mean return on the {args.select_on} rooms: {chosen['mean_return']:.3f}, "
              f"{100 * chosen['accuracy']:.1f}% at {chosen['mean_steps']:.2f} steps)")
    (out / "training.json").write_text(json.dumps(summary, indent=1) + "\n")
    plot_training(summary["curve"], out / "training.png")
    print(f"wrote {out / 'model.zip'}, {out / 'training.json'}, {out / 'training.png'}")


def run_eval(args):
    from agents.policies import make_policy
    from eval.environment import software_environment
    from eval.output import atomic_write
    from eval.policy_eval import evaluate_policy, plot_accuracy_vs_steps, plot_trajectories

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
    from agents.policies import check_policy_name
    from eval.output import prepare_dir
    from eval.policy_eval import episode_plan, fit_belief_agent, load_models, make_active_env

    if not 1 <= args.starts <= 100:
        raise ConfigError(f"--starts must be within 1..100, got {args.starts}")
    if args.rooms is not None and args.rooms < 1:
        raise ConfigError(f"--rooms must be at least 1, got {args.rooms}")
    loaded, loaded_sha = saved_belief(args)
    for name in names:
        if check_policy_name(name).endswith(".zip"):
            if not Path(name).is_file():
                raise ConfigError(f"--policy {name}: no such PPO model file")
            if not args.any_belief:
                check_trained_belief(Path(name), args, loaded_sha)
    models, wants_rgb = load_models(name for name in names if name.endswith(".zip"))   # each zip read once
    for name, (model, _) in models.items():
        if ppo_only and type(model).__name__ != "PPO":
            raise ConfigError(f"--policy {name} is a {type(model).__name__} model: {ppo_only} read a PPO model's "
                              "action probabilities")
    settings = env_settings(args)
    extra = belief_houses(args)
    out = prepare_dir(args.out)
    belief = loaded or fit_belief_agent(args.belief, data=args.belief_data, progress=not args.quiet,
                                        view_env=settings, houses=extra, **args.belief_options)
    described = ({"belief_file": str(Path(args.belief_file).resolve()), "belief_sha256": loaded_sha}
                 if loaded is not None else {"belief": args.belief, "belief_data": args.belief_data,
                                             "belief_options": args.belief_options, "belief_houses": extra})
    env = make_active_env(args.split, belief, rgb=wants_rgb, progress=not args.quiet, **settings)
    plan = episode_plan(env, args.starts, args.seed, args.rooms)
    config = {"split": args.split, "starts": args.starts, "seed": args.seed, **described, **settings,
              "n_rooms": len({index for index, _ in plan})}
    return env, models, plan, config, out


def run_thresholds(args):
    from eval.answer_thresholds import (answer_probability_episodes, choose_threshold, plot_thresholds, point,
                                        threshold_curve, threshold_table)
    from eval.environment import software_environment
    from eval.output import atomic_write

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
    from eval.paired import pooled_policies
    from eval.policy_eval import episode_summary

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


def read_policy_results(path: Path) -> dict:
    """A results.json that `roomenv policy eval` wrote, or an error naming the file and what is wrong."""
    try:
        results = json.loads(path.read_text())
    except (UnicodeDecodeError, ValueError) as error:
        raise ConfigError(f"{path}: not a JSON file ({error})") from None
    except RecursionError:
        raise ConfigError(f"{path}: not a results.json of `roomenv policy eval` (JSON nested too deeply)") from None
    policies = results.get("policies") if isinstance(results, dict) else None
    if not isinstance(policies, dict) or not policies or not all(
            isinstance(row, dict) and isinstance(row.get("episodes"), list) and row["episodes"]
            for row in policies.values()):
        raise ConfigError(f"{path}: not a results.json of `roomenv policy eval` (no policies with episodes)")
    for name, row in policies.items():
        for number, episode in enumerate(row["episodes"]):
            if not isinstance(episode, dict) or not {"correct", "steps", "return", *EPISODE_KEY} <= set(episode):
                raise ConfigError(f"{path}: policy {name!r}, episode {number}: needs correct, steps and return, and "
                                  f"{', '.join(EPISODE_KEY)} (which episode it is: policies are paired by them)")
            if not isinstance(episode["correct"], bool) or not all(
                    isinstance(episode[key], (int, float)) and not isinstance(episode[key], bool)
                    and math.isfinite(episode[key]) for key in ("steps", "return")) or episode["steps"] < 0:
                raise ConfigError(f"{path}: policy {name!r}, episode {number}: correct must be true or false, steps "
                                  f"a finite number >= 0 and return a finite number, got {[episode[k] for k in ('correct', 'steps', 'return')]}")
    return results


def check_trained_belief(model: Path, args, belief_sha256: str | None = None):
    """Refuse to evaluate a PPO model with another belief than the one its run trained it with (as
    its folder's training.json, written by ``roomenv policy train``, says): its answers would be
    silently worse. A model without a training.json beside it, or whose training.json names no belief
    (``agents.ppo.train_ppo`` called from Python), is not checked; one that cannot be read, or is not
    a run's record (a JSON object with ``algo`` and ``env``), or names its belief without the agent
    and its data, is an error. A belief given as --belief-file (``belief_sha256``, its file's SHA-256)
    must be the file the run saved, byte for byte."""
    from eval.policy_eval import house_source

    summary_path = model.parent / "training.json"
    if not summary_path.is_file():
        return
    advice = "mend or remove that file, or pass --any-belief"
    try:
        written = json.loads(summary_path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise ConfigError(f"--policy {model}: its run's {summary_path} cannot be read ({error}), so the belief it "
                          f"was trained with is unknown: {advice}") from None
    if not isinstance(written, dict) or not {"algo", "env"} <= set(written):
        raise ConfigError(f"--policy {model}: its run's {summary_path} is not a record roomenv policy train wrote "
                          f"(a JSON object with 'algo' and 'env'), so the belief it was trained with is unknown: {advice}")
    if "belief" not in written:   # agents.ppo.train_ppo called from Python records none
        return
    trained = written["belief"]
    saved = model.parent / BELIEF_FILE
    if isinstance(trained, dict) and "sha256" in trained:
        if belief_sha256 is not None:
            if belief_sha256 != trained["sha256"]:
                raise ConfigError(f"--belief-file {args.belief_file} is not the belief --policy {model} was trained "
                                  f"with (its run's {summary_path} gives the SHA-256 of another file): pass "
                                  f"--belief-file {saved}, or --any-belief")
            return
        if "agent" not in trained:
            raise ConfigError(f"--policy {model} was trained with a belief read from a file ({summary_path}): "
                              f"evaluate it with --belief-file {saved}, or pass --any-belief")
    elif belief_sha256 is not None:
        raise ConfigError(f"--policy {model}: its run's {summary_path} keeps no belief file to compare "
                          f"--belief-file {args.belief_file} with (it was written before runs saved their belief): "
                          "evaluate it with the belief flags it names, or pass --any-belief")
    if not isinstance(trained, dict) or not {"agent", "data"} <= set(trained):
        raise ConfigError(f"--policy {model}: its run's {summary_path} names its belief without the agent and its "
                          f"data (got {json.dumps(trained)[:200]}): {advice}")
    kept = f", or --belief-file {saved} (no fit)" if "sha256" in trained else ""
    trained = {"agent": trained["agent"], "data": trained["data"], "options": trained.get("options", {}),
               "houses": trained.get("houses")}
    given = {"agent": args.belief, "data": args.belief_data, "options": args.belief_options,
             "houses": None if args.belief_houses is None else house_source(args.belief_houses)["data_path"]}
    if trained != given:
        def houses(belief):
            return f" and the houses {belief['houses']}" if belief["houses"] else ""

        raise ConfigError(
            f"--policy {model} was trained with the belief {trained['agent']!r} on {trained['data']} with options "
            f"{json.dumps(trained['options'])}{houses(trained)} ({summary_path}), not {given['agent']!r} on "
            f"{given['data']} with {json.dumps(given['options'])}{houses(given)}: evaluate it with --belief "
            f"{trained['agent']} --belief-data {trained['data']} --belief-options '{json.dumps(trained['options'])}'"
            + (f" --belief-houses {trained['houses']}" if trained["houses"] else "") + f"{kept}, or pass --any-belief")


POLICY_COLUMNS = ("accuracy", "mean_steps", "mean_return", "n_episodes")
#: a policy's paired comparison with the first policy evaluated (``eval.paired``), in results.csv
PAIRED_COLUMNS = ("difference", "standard_error", "right_alone", "reference_right_alone")


def add_paired(rows: dict) -> None:
    """Give every policy but the first a ``paired`` entry: its comparison with the first on the same
    episodes (``eval.paired.paired_comparison``), the first named as ``reference``."""
    from eval.paired import paired_comparison

    reference, *others = rows
    for name in others:
        rows[name]["paired"] = {"reference": reference,
                                **paired_comparison(rows[name]["episodes"], rows[reference]["episodes"])}


def paired_cell(row: dict) -> str:
    """'+1.3 ± 0.8 (2 / 0)': the difference from the reference in points, its standard error, and
    the episodes this policy / the reference alone gets right; empty for the reference itself."""
    paired = row.get("paired")
    if paired is None:
        return ""
    return (f"{100 * paired['difference']:+.1f} ± {100 * paired['standard_error']:.1f} "
            f"({paired['right_alone']} / {paired['reference_right_alone']})")


def policy_csv(results: dict) -> str:
    """One row per policy: its name, ``POLICY_COLUMNS``, then ``PAIRED_COLUMNS`` as ``paired_*`` (empty
    for the first policy, the reference); the per-episode rows stay in results.json."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(("policy", *POLICY_COLUMNS, *(f"paired_{column}" for column in PAIRED_COLUMNS)))
    for name, row in results["policies"].items():
        paired = row.get("paired", {})
        writer.writerow((name, *(row[column] for column in POLICY_COLUMNS),
                         *(paired.get(column, "") for column in PAIRED_COLUMNS)))
    return text.getvalue()


def policy_table(results: dict) -> str:
    config = results["config"]
    belief = (f"belief from `{config['belief_file']}`" if "belief_file" in config else
              f"belief `{config['belief']}` trained on {config['belief_data']}")
    if "answer_threshold" in config:
        belief += f"; PPO models answer at P(answer) >= {config['answer_threshold']}"
    lines = [f"Active view selection, split `{config['split']}`: {config['n_rooms']} rooms x {config['starts']} "
             f"start poses, {belief}", "",
             *policy_rows(results["policies"])]
    return "\n".join(lines) + "\n"


def policy_rows(rows: dict) -> list[str]:
    """The Markdown table of policies: accuracy, steps, return, episodes and the paired comparison
    with the first policy (points, standard error, episodes right alone: this / the first)."""
    reference = next(iter(rows))
    lines = [f"| policy | room acc. | mean steps | mean return | episodes | vs {reference} |", "|---|---|---|---|---|---|"]
    for name, row in rows.items():
        lines.append(f"| {name} | {100 * row['accuracy']:.1f}% | {row['mean_steps']:.2f} | {row['mean_return']:.3f} | "
                     f"{row['n_episodes']} | {paired_cell(row)} |")
    return lines
