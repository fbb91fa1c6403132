"""The ``roomenv`` command line.

    roomenv houses generate --seed S --count N --out DIR
    roomenv houses preview SCENE --out FILE.png
    roomenv houses builtin [--split all]
    roomenv scene info PATH [--json]          (a habitat-layout scene or a spark-dsg graph)
    roomenv scene export-dsg SCENE --out FILE.json
    roomenv scene import-sh3d HOME.sh3d [--resources PATH] --out DIR
    roomenv houses import-sh3d-examples --out DIR
    roomenv render SCENE --room ID --views N --out DIR
    roomenv bench ...
    roomenv policy train --out RUN
    roomenv policy eval --policy rotate,random-walk,answer-now,RUN/model.zip --split test --out DIR
    roomenv policy thresholds --policy RUN/model.zip --split val --out DIR
    roomenv policy compare A/results.json B/results.json
    roomenv agent convert OLD.pkl NEW.agent --trust-pickle   (an agent pickle from roomenv < 0.4)

Exit codes: 0 success, 1 bad input or failure (message on stderr), 2 usage error.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import time
import warnings
from pathlib import Path

from eval import arguments, bench_cli, policy_cli, render_cli
from eval.output import prepare_dir, prepare_file
from roomenv.errors import ConfigError, RoomenvError
from roomenv.scene import builtin
from roomenv.scene.dsg import is_scene_graph, read_scene_graph, GRAPH_SUFFIXES, write_scene_graph
from roomenv.scene.mp3d import load_scene, publish_scene, write_generated
from roomenv.scene.preview import save_preview
from roomenv.scene.procedural import generate_house
from roomenv.scene.sh3d import import_home, summary_lines, import_examples


def _scene_info(scene) -> dict:
    rooms = []
    for room in scene.rooms:
        objects = scene.objects_in(room.id)
        rooms.append({
            "id": room.id, "level": room.level_id, "region_code": room.region_code,
            "label": room.label, "labels": list(room.labels),
            "bbox": {"lo": [round(v, 4) for v in room.box.lo.tolist()],
                     "hi": [round(v, 4) for v in room.box.hi.tolist()]},
            "n_objects": len(objects),
            "object_counts": {
                space: dict(sorted(collections.Counter(
                    o.label(space) for o in objects if o.label(space) is not None).items()))
                for space in ("nyuClass", "mpcat40")},
        })
    return {
        "scene": scene.id, "source": scene.metadata.get("source"), "n_levels": len(scene.levels),
        "n_regions": len(scene.rooms), "n_objects": len(scene.objects),
        "n_reassigned_objects": scene.metadata.get("reassigned_objects", 0),
        "mesh": str(scene.mesh_path) if scene.mesh_path else None,
        "semantic_mesh": str(scene.semantic_mesh_path) if scene.semantic_mesh_path else None,
        "rooms": rooms,
        **({"object_names": scene.metadata["object_names"]} if "object_names" in scene.metadata else {}),
        "objects": [{"id": o.id, "room": o.room_id, "raw_category": o.raw_category,
                     "nyuClass": o.nyu_class, "mpcat40": o.mpcat40,
                     "position": [round(v, 4) for v in o.position.tolist()]} for o in scene.objects],
    }


def load_any_scene(path):
    """A habitat-layout scene (directory or .house) or a spark-dsg scene graph file."""
    return read_scene_graph(path) if is_scene_graph(path) else load_scene(path)


def cmd_scene_info(args):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_any_scene(args.path)
    info = _scene_info(scene)
    if args.json:
        print(json.dumps(info, indent=1))
        return
    for warning in caught:
        print(f"warning: {warning.message}", file=sys.stderr)
    print(f"scene {info['scene']}: {info['n_levels']} level(s), {info['n_regions']} regions, "
          f"{info['n_objects']} objects")
    if scene.metadata.get("source") == "spark-dsg":
        reports = {space: r for space, r in info["object_names"].items() if r["n_names"]}
        print("  scene graph: no mesh; " + ("object names mapped to labels:" if reports else
                                           "object labels as roomenv wrote them"))
        for space, report in reports.items():
            renamed = ", ".join(f"{m['name']}->{m['label']}" for m in report["mapped"] if m["name"] != m["label"])
            dropped = ", ".join(d["name"] for d in report["dropped"])
            print(f"      {space:<8} {report['n_mapped']} mapped{' (' + renamed + ')' if renamed else ''}, "
                  f"{report['n_dropped']} dropped{': ' + dropped if dropped else ''}")
    elif info["mesh"] is None and info["semantic_mesh"] is None:
        print("  no mesh (.glb or _semantic.ply): language-only episodes, no views")
    elif info["semantic_mesh"] is None:
        print("  warning: no _semantic.ply: rendered 'semantic' views carry no object ids (all -1)")
    for room in info["rooms"]:
        lo, hi = room["bbox"]["lo"], room["bbox"]["hi"]
        size = " x ".join(f"{h - l:.2f}" for l, h in zip(lo, hi))
        label = " / ".join(room["labels"]) or "None"
        print(f"  region {room['id']:>3} [{room['region_code']}] {label:<16} "
              f"{size} m, {room['n_objects']} objects")
        for space in ("nyuClass", "mpcat40"):
            counts = ", ".join(f"{k} x{v}" if v > 1 else k for k, v in room["object_counts"][space].items())
            print(f"      {space:<8} {counts}")


def cmd_scene_export_dsg(args):
    out = Path(args.out)
    if out.suffix.lower() not in GRAPH_SUFFIXES:
        raise ConfigError(f"--out {out}: a scene graph file ends in one of {list(GRAPH_SUFFIXES)} "
                          "(.json: spark-dsg's JSON; the others: its binary encoding)")
    scene = load_any_scene(args.scene)
    prepare_file(out)
    write_scene_graph(scene, out)
    print(f"wrote {out}: {len(scene.rooms)} rooms ({len(scene.labelled_rooms())} labelled), "
          f"{len(scene.objects)} objects, {len(scene.portals)} portals")


def _print_caught(caught):
    for warning in caught:
        print(f"warning: {warning.message}", file=sys.stderr)


def cmd_scene_import_sh3d(args):
    out = prepare_dir(args.out)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        home = import_home(args.home, args.resources, embedding=not args.no_embedding)
    _print_caught(caught)
    directory = publish_scene(home, out)
    print("\n".join(summary_lines(home.summary)))
    print(f"wrote {directory}")


def cmd_houses_import_sh3d_examples(args):
    out = prepare_dir(args.out)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = import_examples(out, embedding=not args.no_embedding)
    _print_caught(caught)
    for _, summary in results:
        print("\n".join(summary_lines(summary)))
    rooms = sum(len(s["rooms_kept"]) for _, s in results)
    print(f"imported {len(results)} example home(s), {rooms} labelled rooms -> {out}")


def cmd_houses_generate(args):
    from tqdm.auto import tqdm

    if args.count < 1:
        raise ConfigError(f"--count must be at least 1, got {args.count}")
    out = prepare_dir(args.out)
    start = time.perf_counter()
    rows = []
    for i in tqdm(range(args.count), desc="generating houses", disable=args.quiet):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            house = generate_house(args.seed + i)
        for warning in caught:
            print(f"warning: {warning.message}", file=sys.stderr)
        directory = write_generated(house, out)
        scene = house.scene
        rows.append((scene.id, len(scene.levels), len(scene.rooms), len(scene.objects),
                     ", ".join(r.label for r in scene.rooms), directory))
    elapsed = time.perf_counter() - start
    for scene_id, levels, rooms, objects, room_labels, directory in rows:
        print(f"{scene_id}: {levels} level(s), {rooms} rooms, {objects} objects -> {directory}")
        print(f"    {room_labels}")
    print(f"{len(rows)} house(s) in {elapsed:.1f} s")


def cmd_houses_preview(args):
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        out = out.with_name(out.name + ".png")
    prepare_file(out)
    path = save_preview(load_scene(args.scene), out)
    print(f"wrote {path}")


def cmd_houses_builtin(args):
    start = time.perf_counter()
    dirs = builtin.ensure_split(args.split)
    print(f"built-in house set {builtin.VERSION} ({args.split}): {len(dirs)} houses in "
          f"{builtin.builtin_dir()} ({time.perf_counter() - start:.1f} s)")


def cmd_agent_convert(args):
    from agents.legacy_pickle import convert_pickled_agent   # torch: only this command needs it

    if not args.trust_pickle:
        raise ConfigError(f"{args.old}: converting unpickles the file, which runs any code it holds: "
                          "pass --trust-pickle if you trust where it came from")
    prepare_file(Path(args.new))
    agent = convert_pickled_agent(args.old, args.new)
    print(f"wrote {args.new} ({type(agent).__name__}, {len(agent.room_labels)} room labels)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="roomenv", description="Room classification benchmark for 3D houses.")
    parser.add_argument("--debug", action="store_true", help="show the full traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True)

    houses = sub.add_parser("houses", help="procedural houses").add_subparsers(dest="action", required=True)
    gen = houses.add_parser("generate", help="generate houses in the Matterport3D habitat layout")
    gen.add_argument("--seed", type=arguments.seed, default=0, help="seed of the first house (house i uses seed+i)")
    gen.add_argument("--count", type=int, default=1)
    gen.add_argument("--out", required=True, help="output directory (one sub-directory per house)")
    gen.add_argument("--quiet", action="store_true", help="no progress bar")
    gen.set_defaults(func=cmd_houses_generate)
    prev = houses.add_parser("preview", help="top-down plan of a scene as PNG")
    prev.add_argument("scene", help="scene directory or .house file")
    prev.add_argument("--out", required=True)
    prev.set_defaults(func=cmd_houses_preview)
    bi = houses.add_parser("builtin", help="generate (or check) the built-in house set")
    bi.add_argument("--split", default="all", choices=["train", "val", "test", "all"])
    bi.set_defaults(func=cmd_houses_builtin)
    ex = houses.add_parser("import-sh3d-examples", help="import the example homes of Debian's sweethome3d package")
    ex.add_argument("--out", required=True, help="output directory (one habitat-layout scene per home)")
    ex.add_argument("--no-embedding", action="store_true", help="map object names by tables and rules only")
    ex.set_defaults(func=cmd_houses_import_sh3d_examples)

    scene = sub.add_parser("scene", help="inspect scenes").add_subparsers(dest="action", required=True)
    info = scene.add_parser("info", help="rooms, labels, boxes and object counts of a scene")
    info.add_argument("path", help="scene directory, .house file or spark-dsg scene graph (.json, .sparkdsg)")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.set_defaults(func=cmd_scene_info)
    export = scene.add_parser("export-dsg", help="write a scene as a spark-dsg scene graph (Hydra's format)")
    export.add_argument("scene", help="scene directory or .house file")
    export.add_argument("--out", required=True, help="FILE.json (spark-dsg JSON) or FILE.sparkdsg (binary)")
    export.set_defaults(func=cmd_scene_export_dsg)
    sh3d = scene.add_parser("import-sh3d", help="import a Sweet Home 3D home into the habitat layout")
    sh3d.add_argument("home", help="a .sh3d file, or a Home.xml whose model paths resolve against --resources")
    sh3d.add_argument("--resources", help="a folder, jar or zip the model paths resolve against "
                      "(default: the home's own zip, then Debian's sweethome3d.jar)")
    sh3d.add_argument("--out", required=True, help="output directory (the scene is written in OUT/<scene>/)")
    sh3d.add_argument("--no-embedding", action="store_true", help="map object names by tables and rules only")
    sh3d.set_defaults(func=cmd_scene_import_sh3d)

    agent = sub.add_parser("agent", help="agent files").add_subparsers(dest="action", required=True)
    convert = agent.add_parser("convert", help="rewrite an agent pickle from roomenv < 0.4 as an agent file "
                               "(unpickles it once: only for a file you trust)")
    convert.add_argument("old", help="the pickled agent file")
    convert.add_argument("new", help="the agent file to write")
    convert.add_argument("--trust-pickle", action="store_true", help="required: you trust the file's origin")
    convert.set_defaults(func=cmd_agent_convert)

    render_cli.add_parser(sub)
    bench_cli.add_parser(sub)
    policy_cli.add_parser(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # output piped into head & co.
        sys.stdout = open(os.devnull, "w")
        return 0
    except (RoomenvError, OSError) as error:
        if args.debug:
            raise
        print(f"roomenv: error: {_message(error)}", file=sys.stderr)
        return 1
    return 0


def _message(error: Exception) -> str:
    """One line: roomenv errors carry their own message; OS errors name the path and the reason."""
    if isinstance(error, OSError) and not isinstance(error, RoomenvError) and error.filename:
        return f"{error.filename}: {error.strerror or error}"
    return str(error) or type(error).__name__


if __name__ == "__main__":
    sys.exit(main())
