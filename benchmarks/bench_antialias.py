"""What anti-aliasing (4x multisampled colour, ``antialias=True``) does for the image agents: the
main job's protocol on the built-in houses (train split -> test split, 16 views per training room,
every fourth pose up to 25 views per test room), once drawn without and once with it (prints a
table; not a test). Each run renders its own views (the view cache keeps them apart).

    python benchmarks/bench_antialias.py [--agents cnn,cnn-scratch,color-histogram] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

from eval.benchmark import BenchConfig, run_benchmark


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default="cnn,cnn-scratch,color-histogram")
    parser.add_argument("--train-split", default="train")
    parser.add_argument("--eval-split", default="test")
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = parser.parse_args(argv)
    agents = tuple(a.strip() for a in args.agents.split(",") if a.strip())
    table = {}
    for antialias in (False, True):
        start = time.perf_counter()
        results = run_benchmark(BenchConfig(agents=agents, train_split=args.train_split, eval_split=args.eval_split,
                                            env_options={"antialias": antialias}))
        seconds = time.perf_counter() - start
        table[antialias] = {name: (r["accuracy"], r["image_accuracy"]) for name, r in results["agents"].items()}
        table[antialias]["seconds"] = seconds
    if args.json:
        print(json.dumps({("on" if k else "off"): v for k, v in table.items()}, indent=1))
        return 0
    print("| agent | without anti-aliasing: room / image | 4x multisampled: room / image |")
    print("|---|---|---|")
    for name in agents:
        off, on = table[False][name], table[True][name]
        print(f"| {name} | {off[0]:.1%} / {off[1]:.1%} | {on[0]:.1%} / {on[1]:.1%} |")
    print(f"| run time (cold view cache for the second) | {table[False]['seconds']:.0f} s | {table[True]['seconds']:.0f} s |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
