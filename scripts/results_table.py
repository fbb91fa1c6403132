"""Merge benchmark result directories into one Markdown table (used for docs/results.md).

    python scripts/results_table.py out/real_nyuClass out/real2_nyuClass ...
"""

import json
import sys
from pathlib import Path


def main():
    rows = {}
    for directory in sys.argv[1:]:
        results = json.loads((Path(directory) / "results.json").read_text())
        space = results["config"]["label_space"]
        for name, row in results["agents"].items():
            rows.setdefault(name, {})[space] = row
    spaces = sorted({s for r in rows.values() for s in r}, reverse=True)
    print("| method | " + " | ".join(f"{s} room acc. | {s} s/room" for s in spaces) + " |")
    print("|---|" + "---|---|" * len(spaces))
    for name, by_space in rows.items():
        cells = []
        for space in spaces:
            row = by_space.get(space)
            cells += [f"{100 * row['accuracy']:.1f}%", f"{row['seconds_per_room']:.3f}"] if row else ["–", "–"]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
