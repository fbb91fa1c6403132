"""``roomenv bench``: run agents on a data source's episodes and write tables and plots."""

from __future__ import annotations

import json

from agents import make_agent
from eval import arguments
from eval.benchmark import DEFAULT_HOLDOUT, BenchConfig, run_benchmark
from eval.environment import software_environment
from eval.output import prepare_dir
from eval.reports import markdown_table, write_all
from roomenv import labels
from roomenv.errors import ConfigError
from roomenv.labels import vocabulary, label_conversion
from roomenv.rooms import OBJECT_NAMES, SOURCES


def add_parser(sub):
    parser = sub.add_parser("bench", help="benchmark agents (results.json/csv/md + plots)")
    parser.add_argument("--source", default="builtin", choices=list(SOURCES),
                        help="source of the evaluation rooms (and of the training rooms unless --train-source)")
    parser.add_argument("--train-source", choices=list(SOURCES),
                        help="train on another source, e.g. Matterport3D room lists (rooms-jsonl) for robot "
                        "scene graphs (--source dsg)")
    parser.add_argument("--train", help="rooms-jsonl: training file; mp3d: dataset directory; dsg: graph file(s), "
                        "comma-separated")
    parser.add_argument("--eval", help="rooms-jsonl: evaluation file; mp3d: dataset directory; dsg: graph file(s), "
                        "comma-separated")
    parser.add_argument("--data", help="mp3d: dataset directory for both --train and --eval")
    parser.add_argument("--object-names", default="labels", choices=list(OBJECT_NAMES),
                        help="rooms-jsonl evaluation file: 'free' maps free-text object names onto the label "
                        "space (reported in results.json)")
    parser.add_argument("--train-object-names", default="labels", choices=list(OBJECT_NAMES),
                        help="the same for the rooms-jsonl training file")
    parser.add_argument("--train-split", default="train")
    parser.add_argument("--eval-split", default="test")
    parser.add_argument("--label-space", default="nyuClass", choices=["nyuClass", "mpcat40"])
    parser.add_argument("--agents", default="majority,logreg,statistical,embedding-mlp,zero-shot-lm",
                        help="comma-separated agent names")
    parser.add_argument("--train-label-space", choices=["nyuClass", "mpcat40"],
                        help="object label space of the training rooms (default: --label-space); "
                        "e.g. mpcat40 with --label-space nyuClass is the paper's transfer experiment")
    parser.add_argument("--extra-train", metavar="FILE",
                        help="a room->object JSONL file of more training rooms (each training room absorbs "
                        "one identical extra room), e.g. nyuClass_train.jsonl when training on mpcat40")
    parser.add_argument("--extra-train-label-space", choices=["nyuClass", "mpcat40"],
                        help="object label space of --extra-train (default: the training one); "
                        "nyuClass rooms become mpcat40 rooms through Matterport's category mapping")
    parser.add_argument("--views", type=int, help="views per evaluation room (rendered sources; default: the "
                        "paper's up to 25 when an agent reads images, else 4)")
    parser.add_argument("--eval-stride", type=int, help="evaluation views are every n-th sampled pose "
                        "(default: the paper's 4 when an agent reads images, else 1)")
    parser.add_argument("--train-views", type=int, default=16, help="views per training room for agents that "
                        "train on images (the paper's 16)")
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--seed", type=arguments.seed, default=0)
    parser.add_argument("--holdout-objects", nargs="?", const=",".join(DEFAULT_HOLDOUT),
                        default="", help="generalisation split: hold out rooms whose informative objects "
                        "include these labels (default list when given without a value)")
    parser.add_argument("--few-objects", type=int, default=0, metavar="N",
                        help="evaluate each room on a seeded random 1..N of its object labels (small "
                        "rooms: Matterport3D test rooms can have 1-3 objects)")
    parser.add_argument("--agent-options", default="{}",
                        help='JSON per agent, e.g. \'{"zero-shot-lm": {"model": "/path/to/lm"}}\'')
    parser.add_argument("--workers", type=int, default=0, metavar="N",
                        help="render and score as Ray tasks, N at a time (one scene per task; needs "
                        "roomenv[ray]); results equal the serial run's")
    parser.add_argument("--ray-address", metavar="ADDR",
                        help="with --workers: join this Ray cluster ('auto' or HOST:PORT, from `ray start "
                        "--head`); default: start Ray on this machine")
    parser.add_argument("--out", required=True)
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(func=run)


def run(args):
    names, options = agents_and_options(args)
    holdout = held_out_objects(args)
    check_extra_train(args)
    train, evaluation = data_paths(args)
    config = BenchConfig(
        source=args.source, train=train, eval=evaluation, train_split=args.train_split,
        train_source=args.train_source, object_names=args.object_names,
        train_object_names=args.train_object_names,
        eval_split=args.eval_split, label_space=args.label_space,
        train_label_space=args.train_label_space, agents=names, views=args.views,
        eval_stride=args.eval_stride, train_views=args.train_views,
        resolution=args.resolution, seed=args.seed,
        holdout_objects=holdout,
        few_objects=args.few_objects, extra_train=args.extra_train,
        extra_train_label_space=args.extra_train_label_space,
        agent_options=options, progress=not args.quiet, workers=args.workers, ray_address=args.ray_address)
    prepare_dir(args.out)   # an unwritable --out fails now, not after hours of work
    results = {**run_benchmark(config), "environment": software_environment()}
    paths = write_all(results, args.out)
    print(markdown_table(results))
    print("wrote " + ", ".join(str(p) for p in paths))


def agents_and_options(args) -> tuple[tuple[str, ...], dict]:
    """--agents and --agent-options, each agent built once so that unknown names, options and option
    values fail before any work."""
    names = tuple(a.strip() for a in args.agents.split(",") if a.strip())
    if not names:
        raise ConfigError(f"--agents names no agent: {args.agents!r}; e.g. --agents logreg,statistical")
    duplicated = sorted({n for n in names if names.count(n) > 1})
    if duplicated:
        raise ConfigError(f"--agents names {duplicated} more than once")
    try:
        options = json.loads(args.agent_options)
    except json.JSONDecodeError as error:
        raise ConfigError(f"--agent-options is not valid JSON: {error.msg}") from None
    if not isinstance(options, dict) or not all(isinstance(v, dict) for v in options.values()):
        raise ConfigError('--agent-options must be a JSON object of objects, e.g. \'{"logreg": {"C": 0.5}}\'')
    for name in names:
        make_agent(name, labels.ROOM_LABELS, labels.vocabulary(args.label_space), args.label_space,
                   **options.get(name, {}))
    stray = sorted(set(options) - set(names))
    if stray:
        raise ConfigError(f"--agent-options names agent(s) {stray} that are not in --agents {list(names)}")
    return names, options


def held_out_objects(args) -> tuple[str, ...]:
    """--holdout-objects, each a label of the label spaces."""
    holdout = tuple(o.strip() for o in args.holdout_objects.split(",") if o.strip())
    if args.holdout_objects and not holdout:
        raise ConfigError(f"--holdout-objects names no object label: {args.holdout_objects!r}")
    known = set(vocabulary(args.train_label_space or args.label_space)) | set(vocabulary(args.label_space))
    unknown = [o for o in holdout if o not in known]
    if unknown:
        raise ConfigError(f"--holdout-objects: {unknown} not in the {args.label_space} object vocabulary")
    return holdout


def check_extra_train(args) -> None:
    """--extra-train's rooms can be converted into the training label space."""
    if args.extra_train:
        label_conversion(args.extra_train_label_space or args.train_label_space or args.label_space,
                         args.train_label_space or args.label_space)


def data_paths(args) -> tuple[str | None, str | None]:
    """(the training data, the evaluation data) the sources read: each source that reads files has
    them, and no path is given that its source would ignore."""
    train_source = args.train_source or args.source
    if args.data and "mp3d" not in (train_source, args.source):
        raise ConfigError(f"--data {args.data} is read by source 'mp3d' only; here it would be ignored: drop it, "
                          "or pass --source mp3d")
    train, evaluation = args.train, args.eval
    if train_source == "mp3d":
        train = train or args.data
    if args.source == "mp3d":
        evaluation = evaluation or args.data
    for flag, source, value in (("--train", train_source, train), ("--eval", args.source, evaluation)):
        if source == "builtin" and value:
            raise ConfigError(f"{flag} {value} would be ignored: source 'builtin' reads the built-in houses (use "
                              f"--{'train-source' if flag == '--train' else 'source'} rooms-jsonl, mp3d or dsg to read it)")
        if source != "builtin" and not value:
            what = {"rooms-jsonl": "a room->object JSONL file", "mp3d": "a dataset directory (or --data DIR)",
                    "dsg": "one or more scene-graph files, comma-separated"}[source]
            raise ConfigError(f"source {source!r} needs {flag}: {what}")
    for flag, source, value in (("--train-object-names", train_source, args.train_object_names),
                                ("--object-names", args.source, args.object_names)):
        if value != "labels" and source != "rooms-jsonl":
            raise ConfigError(f"{flag} {value} applies to rooms-jsonl files (source here: {source!r})")
    return train, evaluation
