"""Aggregate Matterport3D room statistics for the procedural house generator.

Reads the train split of ../shared/data/mp3d_room_objects/ (Matterport3D-derived, never committed)
and writes roomenv/data/room_stats.json with aggregated numbers only:
per room type its frequency, the distribution of distinct object-label counts, and the probability
that each object label appears in a room of that type (nyuClass and mpcat40).

    python scripts/aggregate_room_stats.py [--data ../shared/data/mp3d_room_objects]
"""

import argparse
import collections
import json
from pathlib import Path


def aggregate(path: Path) -> dict:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    by_room = collections.defaultdict(list)
    for row in rows:
        by_room[row["room"]].append(row["objects"])
    stats = {}
    for room, object_sets in sorted(by_room.items()):
        counts = collections.Counter(o for objects in object_sets for o in set(objects))
        sizes = collections.Counter(len(set(objects)) for objects in object_sets)
        stats[room] = {
            "rooms": len(object_sets),
            "frequency": round(len(object_sets) / len(rows), 6),
            "n_labels": {str(k): v for k, v in sorted(sizes.items())},
            "presence": {o: round(c / len(object_sets), 6) for o, c in counts.most_common()},
        }
    return stats


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data/mp3d_room_objects"))
    parser.add_argument("--out", type=Path, default=Path("roomenv/data/room_stats.json"))
    args = parser.parse_args()
    table = {"source": "Matterport3D train split (mp3d_room_objects), aggregated",
             "nyuClass": aggregate(args.data / "nyuClass_train.jsonl"),
             "mpcat40": aggregate(args.data / "mpcat40_train.jsonl")}
    args.out.write_text(json.dumps(table, indent=1, sort_keys=False) + "\n")
    print(f"wrote {args.out}: {len(table['nyuClass'])} room types")


if __name__ == "__main__":
    main()
