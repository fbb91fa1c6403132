"""What mapped furniture textures cost the renderer (prints a table; not a test).

    python benchmarks/bench_sh3d_textures.py [--views 80] [--resolution 128]

Builds a Sweet Home 3D home from the Studio example of Debian's sweethome3d.jar with every piece's
model swapped for a textured model of Debian's sweethome3d-furniture BlendSwap CC0 collection
(its OBJ, MTL and images embedded, as a user's home carries them), imports it twice - as it is,
and with the ``map_Kd`` lines taken out of its MTLs, so each part is drawn in its MTL colour - and
renders the same views of both.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np

from roomenv.scene.furniture import FURNITURE_DIR
from roomenv.scene.mp3d import load_scene, write_generated
from roomenv.scene.sh3d import EXAMPLES, debian_jar, import_home
from roomenv.sim.simulator import Simulator

CATALOGUE = FURNITURE_DIR / "BlendSwap-CC-0.sh3f"


def textured_models(catalogue: zipfile.ZipFile) -> list[tuple[str, list[str]]]:
    """(OBJ path, every file of its folder) of each model whose MTL names a map_Kd image."""
    names = catalogue.namelist()
    models = []
    for mtl in sorted(n for n in names if n.endswith(".mtl")):
        folder = mtl.rsplit("/", 1)[0] + "/"
        files = [n for n in names if n.startswith(folder) and not n.endswith("/")]
        objs = [n for n in files if n.endswith(".obj")]
        if objs and b"map_Kd" in catalogue.read(mtl):
            models.append((objs[0], files))
    return models


def write_home(path: Path, catalogue: zipfile.ZipFile, models, textured: bool):
    studio = zipfile.ZipFile(debian_jar()).read(f"{EXAMPLES}Studio.xml").decode()
    count = iter(range(10**6))
    home = re.sub(r"model='[^']+'", lambda _: f"model='{models[next(count) % len(models)][0]}'", studio)
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        for _, files in models:
            for name in files:
                data = catalogue.read(name)
                if not textured and name.endswith(".mtl"):
                    data = b"\n".join(line for line in data.split(b"\n") if not line.strip().startswith(b"map_Kd"))
                archive.writestr(name, data)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=int, default=80)
    parser.add_argument("--resolution", type=int, default=128)
    args = parser.parse_args(argv)
    if debian_jar() is None or not CATALOGUE.is_file():
        print(f"needs Debian's sweethome3d jar and {CATALOGUE} (scripts/setup.sh installs both)", file=sys.stderr)
        return 1
    catalogue = zipfile.ZipFile(CATALOGUE)
    models = textured_models(catalogue)
    print(f"| furniture (Studio example, {len(models)} textured CC0 models) | images | textured faces | "
          f"frames/s at {args.resolution}x{args.resolution} |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for textured in (True, False):
            path = Path(tmp) / f"Studio_{'textured' if textured else 'colours'}.sh3d"
            write_home(path, catalogue, models, textured)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                home = import_home(path, embedding=False)
            faces = sum(len(m.faces) for name, (m, _) in home.meshes.items() if name.startswith("sh3d_texture"))
            total = sum(len(m.faces) for m, _ in home.meshes.values())
            simulator = Simulator(load_scene(write_generated(home, Path(tmp) / path.stem)), args.resolution,
                                  args.resolution)
            try:
                rng = np.random.default_rng(0)
                rooms = simulator.scene.labelled_rooms()
                poses = [p for k in range(args.views) for p in simulator.sample_poses(rooms[k % len(rooms)].id, rng, 1)]
                for pose in poses[:5]:   # warm-up: shaders compile on first use
                    simulator.render(pose)
                start = time.perf_counter()
                for pose in poses:
                    simulator.render(pose)
                rate = len(poses) / (time.perf_counter() - start)
            finally:
                simulator.close()
            print(f"| {'mapped textures' if textured else 'MTL colours (map_Kd removed)'} | "
                  f"{len(home.summary['textures'])} | {faces:,} of {total:,} | {rate:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
