"""``roomenv bench``: run agents on a data source's episodes and write tables and plots."""

from __future__ import annotations

import json

from eval.benchmark import DEFAULT_HOLDOUT


def add_parser(sub):
    parser = sub.add_parser("bench", help="benchmark agents (results.json/csv/md + plots)")
    parser.add_argument("--source", default="builtin", choices=["builtin", "mp3d", "rooms-jsonl"])
    parser.add_argument("--train", help="rooms-jsonl: training file; mp3d: dataset directory")
    parser.add_argument("--eval", help="rooms-jsonl: evaluation file; mp3d: dataset directory")
    parser.add_argument("--data", help="mp3d: dataset directory for both --train and --eval")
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
    parser.add_argument("--views", type=int, default=4, help="views per room (rendered sources)")
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--holdout-objects", nargs="?", const=",".join(DEFAULT_HOLDOUT),
                        default="", help="generalisation split: hold out rooms whose informative objects "
                        "include these labels (default list when given without a value)")
    parser.add_argument("--few-objects", type=int, default=0, metavar="N",
                        help="evaluate each room on a seeded random 1..N of its object labels (small "
                        "rooms: Matterport3D test rooms can have 1-3 objects)")
    parser.add_argument("--agent-options", default="{}",
                        help='JSON per agent, e.g. \'{"zero-shot-lm": {"model": "/path/to/lm"}}\'')
    parser.add_argument("--out", required=True)
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(func=run)


def run(args):
    from agents import check_options
    from eval.benchmark import BenchConfig, run_benchmark
    from eval.reports import markdown_table, write_all

    names = tuple(a.strip() for a in args.agents.split(",") if a.strip())
    try:
        options = json.loads(args.agent_options)
    except json.JSONDecodeError as error:
        raise ValueError(f"--agent-options is not valid JSON: {error.msg}") from None
    if not isinstance(options, dict) or not all(isinstance(v, dict) for v in options.values()):
        raise ValueError('--agent-options must be a JSON object of objects, e.g. \'{"logreg": {"C": 0.5}}\'')
    for name in names:   # unknown names and options fail before any work
        check_options(name, options.get(name, {}))
    if args.few_objects < 0:
        raise ValueError(f"--few-objects must be 0 (off) or positive, got {args.few_objects}")
    if args.extra_train:
        from roomenv.labels import label_conversion

        label_conversion(args.extra_train_label_space or args.train_label_space or args.label_space,
                         args.train_label_space or args.label_space)
    if args.source == "rooms-jsonl" and not (args.train and args.eval):
        raise ValueError("--source rooms-jsonl needs --train TRAIN.jsonl and --eval EVAL.jsonl")
    train, evaluation = args.train, args.eval
    if args.source == "mp3d":
        train, evaluation = train or args.data, evaluation or args.data
        if not train:
            raise ValueError("--source mp3d needs --data DIR (or --train/--eval)")
    config = BenchConfig(
        source=args.source, train=train, eval=evaluation, train_split=args.train_split,
        eval_split=args.eval_split, label_space=args.label_space,
        train_label_space=args.train_label_space, agents=names, views=args.views,
        resolution=args.resolution, seed=args.seed,
        holdout_objects=tuple(o.strip() for o in args.holdout_objects.split(",") if o.strip()),
        few_objects=args.few_objects, extra_train=args.extra_train,
        extra_train_label_space=args.extra_train_label_space,
        agent_options=options, progress=not args.quiet)
    results = run_benchmark(config)
    paths = write_all(results, args.out)
    print(markdown_table(results))
    print("wrote " + ", ".join(str(p) for p in paths))
