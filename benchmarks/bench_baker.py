"""Light bakers compared on built-in houses, on quality and time (prints a table; not a test).

    pip install --target /tmp/bpy bpy==5.0.1          # Blender's Cycles as a Python module (374 MB wheel)
    pip install --target /tmp/mitsuba mitsuba==3.9.1  # optional; its LLVM variant needs LLVM >= 16:
    apt-get install libllvm19 && export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so
    python benchmarks/bench_baker.py --bpy /tmp/bpy --mitsuba /tmp/mitsuba --houses 33 \
        --images docs/images/baker_comparison.png

Each house's light is baked to its vertices from the same mesh, albedos and lights
(roomenv/scene/light_bake.py's ``scene_lights``): by roomenv's bake on the embree ray-caster, by
Blender Cycles' DIFFUSE bake (direct and one diffuse bounce, as roomenv's) and by the same estimate
on Mitsuba 3 (which has no bake of its own), at a few sample counts, each in its own process
(benchmarks/cycles_bake_worker.py, benchmarks/mitsuba_bake_worker.py). Every face is turned to
the side roomenv's bake lights, so all light the same sides. The reference is a path tracer with
many samples (Cycles by default). Per baker: the time, and its irradiance against the
reference's over the lit surface (area-weighted, on luminance): the median ratio, the share of
the surface within 25% of the reference, the median relative error, and the correlation of log
luminance. ``--images`` renders a few views of the house lit by roomenv's bake and the reference
renderer's, side by side. docs/results.md ("The light baker") has the numbers and the choice.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from roomenv.scene.builtin import ensure_house, split_seeds
from roomenv.scene.light_bake import COLOURS, POWER, bake_light, open_sides, scene_lights, srgb_to_linear
from roomenv.scene.mesh import mean_colour
from roomenv.sim.simulator import Simulator

WORKERS = {name: Path(__file__).with_name(f"{name}_bake_worker.py") for name in ("cycles", "mitsuba")}
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
#: irradiance under which relative error is taken against this floor (a dark corner's 0.01 against
#: 0.02 is not a 100% error that matters)
DARK = 0.03


def house_inputs(sim: Simulator):
    """(vertices, faces, linear albedo per vertex, area per vertex, cached embree light or None) of a scene."""
    vertices, faces, albedo, light, offset = [], [], [], [], 0
    for part in sim.mesh.parts:
        vertices.append(part.vertices)
        faces.append(part.faces + offset)
        offset += len(part.vertices)
        colours = np.tile(mean_colour(part.texture), (len(part.vertices), 1)) if part.texture is not None \
            else part.colors
        albedo.append(srgb_to_linear(np.asarray(colours[:, :3], dtype=np.float64) / 255.0))
        light.append(part.light)
    cached = None if any(part is None for part in light) else np.concatenate(light).astype(np.float64)
    vertices, faces = np.concatenate(vertices).astype(np.float64), np.concatenate(faces)
    corners = vertices[faces]
    face_area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1) / 2
    area = np.zeros(len(vertices))
    np.add.at(area, faces.reshape(-1), np.repeat(face_area / 3, 3))
    return vertices, faces, np.concatenate(albedo), area, cached


def window_panes(objects) -> dict[str, np.ndarray]:
    """Each window's pane among a scene's ``objects`` (centre, facing, horizontal axis, width and
    height), as _daylight lights it."""
    rows = []
    for obj in objects:
        if obj.nyu_class != "window":
            continue
        obb = obj.obb
        axes = np.stack([obb.axis0, obb.axis1, np.cross(obb.axis0, obb.axis1)])
        thin = int(np.argmin(obb.radii))
        along = int(np.argmax(np.where(np.arange(3) == 2, -1, obb.radii)))
        rows.append((obb.center, axes[thin], axes[along], (2 * obb.radii[along], 2 * obb.radii[2])))
    return {"window_center": np.array([r[0] for r in rows]).reshape(-1, 3),
            "window_facing": np.array([r[1] for r in rows]).reshape(-1, 3),
            "window_along": np.array([r[2] for r in rows]).reshape(-1, 3),
            "window_size": np.array([r[3] for r in rows]).reshape(-1, 2),
            "window_colour": np.tile(COLOURS["daylight"], (len(rows), 1)),
            "window_power": np.full(len(rows), POWER["daylight"])}


def facing_sides(vertices: np.ndarray, faces: np.ndarray, sides: np.ndarray) -> np.ndarray:
    """``faces`` with the winding of each turned, where needed, to face the side roomenv's bake
    lights at its corners (``sides``, from ``open_sides``): Cycles bakes a face on the side its
    normal points to, so it then lights the same sides (a model wound inside out would otherwise
    be baked from its inside, black)."""
    corners = vertices[faces]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    turned = np.einsum("ij,ij->i", normals, sides[faces].sum(axis=1)) < 0
    return np.where(turned[:, None], faces[:, ::-1], faces)


def worker_bake(renderer: str, scene_npz: Path, samples: int, path: str, out_dir: Path) -> tuple[np.ndarray, float]:
    """(light, seconds) of a bake by benchmarks/{renderer}_bake_worker.py in its own process, with
    ``path`` (where bpy or mitsuba was installed) first on its module path."""
    out = out_dir / f"{renderer}_{samples}.npy"
    env = dict(os.environ, PYTHONPATH=path)
    start = time.perf_counter()
    result = subprocess.run([sys.executable, str(WORKERS[renderer]), str(scene_npz), str(out), str(samples)], env=env,
                            capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if result.returncode != 0 or not out.is_file():
        raise SystemExit(f"the {renderer} worker failed ({result.returncode}):\n{result.stderr[-3000:]}")
    print("  " + result.stdout.strip().splitlines()[-1])
    return np.load(out).astype(np.float64), seconds


def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cumulative, cumulative[-1] / 2)])


def agreement(light: np.ndarray, reference: np.ndarray, area: np.ndarray) -> dict[str, float]:
    """A bake's luminance against the reference's, weighted by surface area, over the surface that
    either lights (above DARK: the insides of walls and the tops of ceilings, half of a house's
    area, are black in both and left out). ``scale`` is the median ratio (a mean would be ruled by
    the few square centimetres a lamp touches)."""
    y, y_ref = light @ LUMINANCE, reference @ LUMINANCE
    lit = (y > DARK) | (y_ref > DARK)
    y, y_ref, area = y[lit], y_ref[lit], area[lit]
    weights = area / area.sum()
    relative = np.abs(y - y_ref) / np.maximum(y_ref, DARK)
    log, log_ref = np.log(y + 0.01), np.log(y_ref + 0.01)
    mean, mean_ref = weights @ log, weights @ log_ref
    covariance = weights @ ((log - mean) * (log_ref - mean_ref))
    correlation = covariance / np.sqrt((weights @ (log - mean) ** 2) * (weights @ (log_ref - mean_ref) ** 2))
    return {"scale": weighted_median(np.maximum(y, DARK) / np.maximum(y_ref, DARK), weights),
            "within_25pct": float(weights @ (relative <= 0.25)), "median_error": weighted_median(relative, weights),
            "log_correlation": float(correlation)}


def surface_classes(sim: Simulator, sides: np.ndarray, lights) -> dict[str, np.ndarray]:
    """Masks over the vertices: the floors, ceilings and walls (the architecture's materials, by the
    side lit), the furniture (everything else), and the surface by its distance to the nearest lamp."""
    from roomenv.scene.materials import MATERIALS

    architecture = np.concatenate([np.full(len(part.vertices), part.name.split("_", 1)[-1] in MATERIALS)
                                   for part in sim.mesh.parts])
    vertices = np.concatenate([part.vertices for part in sim.mesh.parts]).astype(np.float64)
    lamps = np.array([light.position for light in lights if light.facing is None]).reshape(-1, 3)
    nearest = np.min(np.linalg.norm(vertices[:, None] - lamps[None], axis=2), axis=1) if len(lamps) else \
        np.full(len(vertices), np.inf)
    return {"floors": architecture & (sides[:, 2] > 0.9), "ceilings": architecture & (sides[:, 2] < -0.9),
            "walls": architecture & (np.abs(sides[:, 2]) < 0.1), "furniture": ~architecture,
            "< 0.5 m from a lamp": nearest < 0.5, "0.5-2 m": (nearest >= 0.5) & (nearest < 2.0), "> 2 m": nearest >= 2.0}


def breakdown(light: np.ndarray, reference: np.ndarray, area: np.ndarray, classes: dict) -> dict[str, float]:
    """A bake's median ratio to the reference (area-weighted, over the lit surface) on each class."""
    y, y_ref = light @ LUMINANCE, reference @ LUMINANCE
    lit = (y > DARK) | (y_ref > DARK)
    ratio = np.maximum(y, DARK) / np.maximum(y_ref, DARK)
    return {name: weighted_median(ratio[mask & lit], area[mask & lit]) if (mask & lit).any() else float("nan")
            for name, mask in classes.items()}


def embree_variants(vertices, faces, albedo, lights, seed: int) -> dict[str, tuple[np.ndarray, float]]:
    """roomenv's bake with more shadow points, its lights reaching every room, and more bounce rays."""
    import dataclasses

    everywhere = [dataclasses.replace(light, reach=None) for light in lights]
    variants = {}
    for name, shadow, reach_all, bounce in (("8 shadow points", 8, False, 16), ("lights reach every room", 2, True, 16),
                                            ("both", 8, True, 16), ("both, 64 bounce rays", 8, True, 64)):
        start = time.perf_counter()
        light = bake_light(vertices, faces, albedo, everywhere if reach_all else lights, seed, bounce_rays=bounce,
                           shadow_rays=shadow)
        variants[f"embree: {name}"] = (light, time.perf_counter() - start)
    return variants


def side_by_side(sim: Simulator, lights: dict[str, np.ndarray], out: Path, views: int = 4, seed: int = 0):
    """``views`` poses of the house (rooms in turn), a column per bake, as one PNG."""
    from PIL import Image, ImageDraw

    from roomenv.sim.renderer import Renderer

    rng = np.random.default_rng(seed)
    rooms = [room.id for room in sim.scene.rooms]
    poses = [sim.sample_poses(rooms[k % len(rooms)], rng, max_poses=1)[0] for k in range(views)]
    columns = []
    for name, light in lights.items():
        offset = 0
        for part in sim.mesh.parts:
            part.light = light[offset:offset + len(part.vertices)].astype(np.float32)
            offset += len(part.vertices)
        renderer = Renderer(sim.mesh, 224, 224, cull_textured=True)
        column = np.concatenate([renderer.render(sim.camera(pose))["rgb"] for pose in poses], axis=0)
        renderer.close()
        image = Image.fromarray(column)
        ImageDraw.Draw(image).text((4, 4), name, fill=(255, 255, 0))
        columns.append(np.asarray(image))
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(columns, axis=1)).save(out)
    print(f"wrote {out}")


def write_scene(path: Path, sim: Simulator, vertices, faces, albedo, lights, sides):
    """The workers' input (benchmarks/cycles_bake_worker.py describes it): each face turned to the
    side roomenv's bake lights (``sides``), with those sides as ``normals``."""
    lamps = [light for light in lights if light.facing is None]
    np.savez(path, vertices=vertices, faces=facing_sides(vertices, faces, sides), albedo=albedo, normals=sides,
             lamp_position=np.array([lamp.position for lamp in lamps]).reshape(-1, 3),
             lamp_colour=np.array([lamp.colour for lamp in lamps]).reshape(-1, 3),
             lamp_power=np.array([lamp.power for lamp in lamps]),
             lamp_radius=np.array([lamp.radius for lamp in lamps]), **window_panes(sim.scene.objects))


def compare_house(seed: int, args) -> list[tuple]:
    """(house, baker, seconds, agreement with the reference, scale by surface) of every bake of one
    built-in house."""
    sim = Simulator(ensure_house(seed))
    vertices, faces, albedo, area, cached = house_inputs(sim)
    lights, bake_seed = scene_lights(sim.scene), sim.scene.metadata.get("seed", 0)
    print(f"house {seed}: {len(vertices):,} vertices, {len(faces):,} triangles, {len(lights)} lights")
    start = time.perf_counter()
    embree = bake_light(vertices, faces, albedo, lights, bake_seed)
    bakes = {"embree (roomenv)": (embree, time.perf_counter() - start)}
    print(f"  embree: {bakes['embree (roomenv)'][1]:.1f} s" + ("" if cached is None else
          f", the cached bake reproduced to {np.abs(embree - cached).max():.3g} (float16)"))
    sides = open_sides(vertices, faces, bake_seed)
    paths = {"cycles": args.bpy, "mitsuba": args.mitsuba}
    reference_name = f"{args.reference} {args.reference_samples} spp (reference)"
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp) if args.keep is None else args.keep / f"house_{seed}"
        work.mkdir(parents=True, exist_ok=True)
        write_scene(work / "scene.npz", sim, vertices, faces, albedo, lights, sides)
        reference = worker_bake(args.reference, work / "scene.npz", args.reference_samples, paths[args.reference], work)
        for renderer, path in paths.items():
            for samples in args.samples if path else ():
                bakes[f"{renderer} {samples} spp"] = worker_bake(renderer, work / "scene.npz", samples, path, work)
        if args.keep is not None:
            np.save(work / "embree.npy", embree)
    if args.variants:
        bakes.update(embree_variants(vertices, faces, albedo, lights, bake_seed))
    bakes[reference_name] = reference
    if args.images is not None:   # roomenv's, the reference renderer at the most samples timed, the reference
        shown = ["embree (roomenv)", f"{args.reference} {max(args.samples)} spp", reference_name]
        side_by_side(sim, {name: bakes[name][0] for name in shown}, args.images)
    classes = surface_classes(sim, sides, lights)
    sim.close()
    return [(seed, name, seconds, agreement(light, reference[0], area), breakdown(light, reference[0], area, classes))
            for name, (light, seconds) in bakes.items()]


def closed_room(args, samples: int = 512):
    """The bakers in one closed 4 x 4 x 2.6 m room with a 1 x 1 m table and one ceiling lamp (grey
    surfaces, albedo 0.5): the mean light of its floor, walls, ceiling and the table's top and
    underside, where no house's complexity comes between them; then the direct light alone (albedo
    0, which Cycles' bake cannot divide by), and the inverse-square law's for a point lamp."""
    import trimesh

    from roomenv.scene.light_bake import Light

    def box(lo, hi):
        mesh = trimesh.creation.box(extents=np.subtract(hi, lo))
        mesh.apply_translation(np.add(lo, hi) / 2)
        return trimesh.Trimesh(*trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, 0.25), process=False)

    room, table = box([-2, -2, 0], [2, 2, 2.6]), box([-0.5, -0.5, 0.72], [0.5, 0.5, 0.75])
    room.invert()   # seen from inside
    mesh = trimesh.util.concatenate([room, table])
    vertices, faces = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces)
    lamp = Light((0.0, 0.0, 2.35), (1.0, 1.0, 1.0), 2.2, 0.25)
    sides = open_sides(vertices, faces)
    bakes = {}
    for grey in (0.5, 0.0):
        renderers = {"cycles": args.bpy if grey else None, "mitsuba": args.mitsuba}
        suffix = "" if grey else ", direct light only"
        bakes.update({f"{name}{suffix}": light for name, light in
                      _room_bakes(vertices, faces, sides, np.full((len(vertices), 3), grey), lamp, renderers,
                                  samples).items()})
    offset = np.asarray(lamp.position) - vertices
    distance = np.linalg.norm(offset, axis=1)
    cosine = np.maximum(np.einsum("ij,ij->i", offset, sides), 0.0) / distance
    bakes["inverse square, a point lamp, no shadows"] = np.repeat((lamp.power * cosine / distance ** 2)[:, None], 3, axis=1)
    up, down, z = sides[:, 2] > 0.9, sides[:, 2] < -0.9, vertices[:, 2]
    places = {"floor": up & (z < 0.01), "walls": np.abs(sides[:, 2]) < 0.1, "ceiling": down & (z > 2.59),
              "table top": up & (z > 0.7), "table underside": down & (z < 1.0)}
    print("\n| closed room, mean light | " + " | ".join(places) + " |")
    print("|---|" + "---|" * len(places))
    for name, light in bakes.items():
        y = light @ LUMINANCE
        print(f"| {name} | " + " | ".join(f"{y[mask].mean():.3f}" for mask in places.values()) + " |")


def _room_bakes(vertices, faces, sides, albedo, lamp, renderers: dict, samples: int) -> dict[str, np.ndarray]:
    """roomenv's bake of a scene lit by one lamp, and each renderer's whose path is given."""
    bakes = {"embree (roomenv)": bake_light(vertices, faces, albedo, [lamp])}
    with tempfile.TemporaryDirectory() as tmp:
        np.savez(Path(tmp) / "room.npz", vertices=vertices, faces=facing_sides(vertices, faces, sides), albedo=albedo,
                 normals=sides, lamp_position=np.array([lamp.position]), lamp_colour=np.array([lamp.colour]),
                 lamp_power=np.array([lamp.power]), lamp_radius=np.array([lamp.radius]), **window_panes([]))
        for renderer, path in renderers.items():
            if path:
                bakes[f"{renderer} {samples} spp"] = worker_bake(renderer, Path(tmp) / "room.npz", samples, path,
                                                                 Path(tmp))[0]
    return bakes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bpy", help="directory holding bpy (pip install --target DIR bpy==5.0.1)")
    parser.add_argument("--houses", type=int, nargs="+", default=[split_seeds("test")[1]],
                        help="built-in house seeds (default: the test split's second, its smallest)")
    parser.add_argument("--mitsuba", help="directory holding mitsuba (pip install --target DIR mitsuba==3.9.1); "
                        "its LLVM variant needs LLVM >= 16: apt-get install libllvm19, and DRJIT_LIBLLVM_PATH set "
                        "to /usr/lib/x86_64-linux-gnu/libLLVM-19.so")
    parser.add_argument("--samples", type=int, nargs="+", default=[16, 64, 128],
                        help="sample counts timed, for Cycles and for Mitsuba")
    parser.add_argument("--reference", choices=("cycles", "mitsuba"), default="cycles",
                        help="the path tracer whose many-sample bake is the reference (default: cycles, whose light "
                        "tree samples a house's many lights with far less noise)")
    parser.add_argument("--reference-samples", type=int, default=512)
    parser.add_argument("--images", type=Path, help="PNG of views lit by each bake, side by side")
    parser.add_argument("--variants", action="store_true",
                        help="also bake roomenv's way with more shadow points, lights reaching every room, more bounce rays")
    parser.add_argument("--closed-room", action="store_true",
                        help="instead of houses, compare the bakers in one closed room with a table and a ceiling lamp")
    parser.add_argument("--keep", type=Path, help="folder to keep each house's inputs and bakes in (.npz, .npy)")
    args = parser.parse_args(argv)
    if not (args.bpy or args.mitsuba):
        parser.error("give --bpy or --mitsuba (or both): the bakers roomenv's is compared with")
    for option, path in (("--bpy", args.bpy), ("--mitsuba", args.mitsuba)):
        if path and not Path(path).is_dir():
            parser.error(f"{option} {path}: no such folder (pip install --target FOLDER ...)")
    if not {"cycles": args.bpy, "mitsuba": args.mitsuba}[args.reference]:
        parser.error(f"the reference is {args.reference}: give --{'bpy' if args.reference == 'cycles' else 'mitsuba'}")
    if args.closed_room:
        closed_room(args)
        return 0
    rows = [row for seed in args.houses for row in compare_house(seed, args)]
    print("\n| house | baker | seconds | median ratio | surface within 25% | median error | log-luminance correlation |")
    print("|---|---|---|---|---|---|---|")
    for seed, name, seconds, score, _ in rows:
        print(f"| {seed} | {name} | {seconds:.1f} | {score['scale']:.2f} | {score['within_25pct']:.1%} "
              f"| {score['median_error']:.1%} | {score['log_correlation']:.3f} |")
    names = list(rows[0][4])
    print("\nmedian ratio to the reference, by surface (area-weighted, over the lit surface):\n")
    print("| house | baker | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for seed, name, _, _, scales in rows:
        print(f"| {seed} | {name} | " + " | ".join(f"{scales[k]:.2f}" for k in names) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
