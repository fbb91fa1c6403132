"""Bake a scene's light to its vertices with Mitsuba 3 (PyPI ``mitsuba``): the worker that
``benchmarks/bench_baker.py`` runs in its own process, with mitsuba's directory on ``PYTHONPATH``.

    python benchmarks/mitsuba_bake_worker.py SCENE.npz LIGHT.npy SAMPLES

Mitsuba renders images and has no bake, so this is the estimator a bake on Mitsuba would be, on
its own ray tracing, emitters and BSDFs (the ``llvm_ad_rgb`` variant, vectorised over every
vertex): at each vertex, 2 mm off the surface along SCENE.npz's ``normals`` (the sides roomenv's
bake lights, so that only the light transport differs), SAMPLES emitter samples
(``Scene.sample_emitter_direction``, shadow rays included) times the cosine give the direct light,
and SAMPLES cosine-weighted rays, each bringing back the albedo times one emitter sample's light
where it lands, give one diffuse bounce. Lamps are spheres of the light's radius with radiance
intensity / (pi r^2); a window is a rectangle over its pane, emitting to both sides, of radiance
``window_power / height`` (the same intensity straight through the pane as roomenv's daylight).
SCENE.npz is described in benchmarks/cycles_bake_worker.py.
"""

import sys
import time

import drjit as dr
import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")

OFFSET = 2e-3


def write_ply(path, vertices, faces, albedo):
    """A binary PLY with a colour per vertex (Mitsuba reads r, g, b as the ``vertex_color`` attribute)."""
    vertex = np.zeros(len(vertices), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                            ("r", "<f4"), ("g", "<f4"), ("b", "<f4")])
    for k, name in enumerate("xyz"):
        vertex[name] = vertices[:, k]
    for k, name in enumerate("rgb"):
        vertex[name] = albedo[:, k]
    face = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", 3)])
    face["n"], face["i"] = 3, faces
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property float r\nproperty float g\nproperty float b\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    with open(path, "wb") as stream:
        stream.write(header.encode("ascii"))
        stream.write(vertex.tobytes())
        stream.write(face.tobytes())


def scene_dict(data, ply_path):
    scene = {"type": "scene", "house": {
        "type": "ply", "filename": str(ply_path), "face_normals": True,
        "bsdf": {"type": "twosided", "material": {
            "type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_color"}}}}}
    for k, (position, colour, power, radius) in enumerate(zip(data["lamp_position"], data["lamp_colour"],
                                                             data["lamp_power"], data["lamp_radius"])):
        radiance = np.asarray(colour) * float(power) / (np.pi * float(radius) ** 2)
        scene[f"lamp{k}"] = {"type": "sphere", "center": [float(v) for v in position], "radius": float(radius),
                             "emitter": {"type": "area", "radiance": {"type": "rgb", "value": radiance.tolist()}}}
    for k, (center, facing, along, size, colour, power) in enumerate(zip(
            data["window_center"], data["window_facing"], data["window_along"], data["window_size"],
            data["window_colour"], data["window_power"])):
        radiance = (np.asarray(colour) * float(power) / float(size[1])).tolist()
        for side in (1.0, -1.0):   # both sides of the pane, each in front of the window's glass
            normal = side * np.asarray(facing, dtype=float)
            up = np.cross(normal, along)
            rotation = np.eye(4)
            rotation[:3, 0], rotation[:3, 1], rotation[:3, 2] = along * size[0] / 2, up * size[1] / 2, normal
            rotation[:3, 3] = np.asarray(center) + 0.08 * normal
            scene[f"window{k}{side:+.0f}"] = {"type": "rectangle", "to_world": mi.ScalarTransform4f(rotation.tolist()),
                                             "emitter": {"type": "area", "radiance": {"type": "rgb", "value": radiance}}}
    return scene


def direct(scene, si, normal, sampler):
    """One emitter sample's irradiance at interactions ``si`` on the side of ``normal``."""
    ds, weight = scene.sample_emitter_direction(si, sampler.next_2d(), True)
    cosine = dr.dot(ds.d, normal)
    return weight * dr.select(cosine > 0, cosine, 0.0)   # (dr.maximum: the system's LLVM lacks fmaximum)


def bake(scene, vertices, normals, samples, seed=0, batch=8):
    """(V, 3) irradiance: ``samples`` emitter samples and ``samples`` one-bounce rays per vertex."""
    total = np.zeros((len(vertices), 3))
    for first in range(0, samples, batch):
        count = min(batch, samples - first)
        n = len(vertices) * count
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(seed + first, n)
        points = np.repeat(vertices + OFFSET * normals, count, axis=0)
        ns = mi.Vector3f(*np.repeat(normals, count, axis=0).T.astype(np.float32))
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.p, si.n = mi.Point3f(*points.T.astype(np.float32)), ns
        si.sh_frame = mi.Frame3f(ns)
        light = direct(scene, si, ns, sampler)
        ray = si.spawn_ray(si.sh_frame.to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d())))
        hit = scene.ray_intersect(ray)
        facing = dr.select(dr.dot(hit.n, ray.d) < 0, hit.n, -hit.n)   # the side the ray arrives at
        hit.n = facing
        hit.sh_frame = mi.Frame3f(facing)
        albedo = hit.bsdf().eval_diffuse_reflectance(hit)
        gathered = dr.select(hit.is_valid() & ~hit.shape.is_emitter(), albedo * direct(scene, hit, facing, sampler), 0.0)
        light += gathered
        light = dr.select(dr.isfinite(light[0] + light[1] + light[2]), light, 0.0)   # a degenerate sample (1 in 10^4)
        values = np.stack([np.asarray(light[k]) for k in range(3)], axis=1).reshape(len(vertices), count, 3)
        total += values.sum(axis=1)
    return total / samples


def main(scene_path, out_path, samples):
    data = dict(np.load(scene_path))
    start = time.perf_counter()
    vertices, faces = data["vertices"].astype(np.float64), data["faces"].astype(np.int64)
    ply = str(out_path) + ".ply"
    write_ply(ply, vertices, faces, data["albedo"])
    scene = mi.load_dict(scene_dict(data, ply))
    built = time.perf_counter()
    light = bake(scene, vertices, data["normals"].astype(np.float64), int(samples))
    baked = time.perf_counter()
    np.save(out_path, light.astype(np.float32))
    print(f"mitsuba: built in {built - start:.1f} s, baked {samples} samples in {baked - built:.1f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3])
