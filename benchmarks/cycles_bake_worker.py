"""Bake a scene's light to its vertices with Blender's Cycles (PyPI ``bpy``): the worker that
``benchmarks/bench_baker.py`` runs in its own process, with bpy's directory on ``PYTHONPATH``
(bpy brings its own numpy, so it is kept out of roomenv's environment).

    python benchmarks/cycles_bake_worker.py SCENE.npz LIGHT.npy SAMPLES

SCENE.npz (written by bench_baker.py) holds the mesh (``vertices``, ``faces``, linear ``albedo``
per vertex), the point lights (``lamp_position``, ``lamp_colour``, ``lamp_power``, ``lamp_radius``:
roomenv's ``Light`` with its irradiance at 1 m as the intensity) and the windows (``window_center``,
``window_facing``, ``window_along``, ``window_size`` (width, height), ``window_colour``,
``window_power``: daylight emitted to both sides, its intensity straight through the pane
``window_power * width``) and ``normals``, the side of the surface roomenv's bake lights at each
vertex (Cycles bakes a face on the side it faces, so bench_baker.py turns the faces to them; the
Mitsuba worker reads them). LIGHT.npy gets (V, 3) float32 linear irradiance, as roomenv's bake
stores it. Cycles' DIFFUSE bake without its colour pass gives irradiance / pi; a point light of
``energy`` watts has intensity energy / (4 pi), an area light's is energy / pi straight ahead
(both checked against the inverse-square law on a single quad). One diffuse bounce, as roomenv's.
"""

import sys
import time

import bpy  # first: it puts Blender's own modules (addon_utils, mathutils) on the path
import addon_utils
import numpy as np
from mathutils import Vector


def build(data):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.max_bounces = scene.cycles.diffuse_bounces = 1
    scene.cycles.glossy_bounces = scene.cycles.transmission_bounces = scene.cycles.volume_bounces = 0
    scene.cycles.transparent_max_bounces = 0
    # unbiased: Blender's defaults clamp indirect samples at 10 and skip lights under 0.01
    scene.cycles.sample_clamp_direct = scene.cycles.sample_clamp_indirect = 0.0
    scene.cycles.light_sampling_threshold = 0.0
    vertices, faces = data["vertices"].astype(np.float32), data["faces"].astype(np.int32)
    mesh = bpy.data.meshes.new("scene")
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.ravel())
    mesh.loops.add(faces.size)
    mesh.loops.foreach_set("vertex_index", faces.ravel())
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.update()
    albedo = mesh.color_attributes.new("albedo", "FLOAT_COLOR", "POINT")
    albedo.data.foreach_set("color", np.hstack([data["albedo"], np.ones((len(vertices), 1))]).astype(np.float32).ravel())
    light = mesh.color_attributes.new("light", "FLOAT_COLOR", "POINT")
    mesh.color_attributes.active_color = light
    material = bpy.data.materials.new("albedo")
    material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    attribute, diffuse, output = nodes.new("ShaderNodeAttribute"), nodes.new("ShaderNodeBsdfDiffuse"), \
        nodes.new("ShaderNodeOutputMaterial")
    attribute.attribute_name = "albedo"
    links.new(attribute.outputs["Color"], diffuse.inputs["Color"])
    links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
    mesh.materials.append(material)
    obj = bpy.data.objects.new("scene", mesh)
    scene.collection.objects.link(obj)
    add_lights(scene, data)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return mesh, light


def add_lights(scene, data):
    """The lamps as sphere lights, each window as an area light on both sides of its pane."""
    for k, (position, colour, power, radius) in enumerate(zip(data["lamp_position"], data["lamp_colour"],
                                                             data["lamp_power"], data["lamp_radius"])):
        lamp = bpy.data.lights.new(f"lamp{k}", "POINT")
        lamp.energy, lamp.color, lamp.shadow_soft_size = 4 * np.pi * float(power), tuple(map(float, colour)), float(radius)
        # a sphere light, as Mitsuba's and the physics': Blender's default softens the fall-off
        # near what the light touches (a lamp's shade), which left Cycles 8-38% darker than Mitsuba
        lamp.use_soft_falloff = False
        lamp_obj = bpy.data.objects.new(f"lamp{k}", lamp)
        lamp_obj.location = tuple(map(float, position))
        scene.collection.objects.link(lamp_obj)
    for k, (center, facing, along, size, colour, power) in enumerate(zip(
            data["window_center"], data["window_facing"], data["window_along"], data["window_size"],
            data["window_colour"], data["window_power"])):
        for side in (1.0, -1.0):   # both sides of the pane, each in front of the window's glass
            area = bpy.data.lights.new(f"window{k}{side:+.0f}", "AREA")
            area.shape, area.size, area.size_y = "RECTANGLE", float(size[0]), float(size[1])
            area.energy, area.color = np.pi * float(power) * float(size[0]), tuple(map(float, colour))
            area_obj = bpy.data.objects.new(area.name, area)
            direction = Vector(tuple(map(float, side * np.asarray(facing))))
            area_obj.location = tuple(map(float, np.asarray(center) + side * 0.08 * np.asarray(facing)))
            area_obj.rotation_mode = "QUATERNION"
            area_obj.rotation_quaternion = direction.to_track_quat("-Z", "Y")
            scene.collection.objects.link(area_obj)


def main(scene_path, out_path, samples):
    addon_utils.enable("cycles", default_set=True)
    data = dict(np.load(scene_path))
    start = time.perf_counter()
    mesh, light = build(data)
    scene = bpy.context.scene
    scene.cycles.samples = int(samples)
    scene.render.threads_mode = "AUTO"
    built = time.perf_counter()
    bpy.ops.object.bake(type="DIFFUSE", pass_filter={"DIRECT", "INDIRECT"}, target="VERTEX_COLORS")
    baked = time.perf_counter()
    values = np.zeros(len(mesh.vertices) * 4, dtype=np.float32)
    light.data.foreach_get("color", values)
    np.save(out_path, (values.reshape(-1, 4)[:, :3] * np.pi).astype(np.float32))
    print(f"cycles: built in {built - start:.1f} s, baked {samples} samples in {baked - built:.1f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3])
