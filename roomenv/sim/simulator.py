"""The simulator of one scene: renders views, computes free space, samples camera poses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from roomenv.errors import ConfigError
from roomenv.scene.model import Scene
from roomenv.scene.mp3d import load_mesh, load_scene
from roomenv.sim.camera import Camera
from roomenv.sim.freespace import FreeSpaceGrid, Pose, compute_free_space, sample_camera_poses
from roomenv.sim.raycast import RayCaster
from roomenv.sim.renderer import Renderer
from roomenv.sim.view_cache import ViewCache

BACKENDS = ("opengl", "raycast")


class Simulator:
    """Loads a scene's mesh once; ``close()`` releases the GL resources (twice is safe)."""

    def __init__(self, scene: Scene | str | Path, width: int = 224, height: int = 224,
                 hfov_deg: float = 90.0, backend: str = "opengl", gl_context=None,
                 view_cache: str | Path | None = None, cache_keys=("rgb", "depth", "semantic"),
                 samples: int = 0):
        if backend not in BACKENDS:
            raise ConfigError(f"unknown render backend {backend!r}; expected one of {list(BACKENDS)}")
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self.width, self.height, self.hfov_deg, self.backend = width, height, hfov_deg, backend
        self.mesh = load_mesh(self.scene)
        self.raycaster = RayCaster(self.mesh)
        self.renderer = None
        if backend == "opengl":
            closed = self.scene.metadata.get("source") == "procedural"
            self.renderer = Renderer(self.mesh, width, height, ctx=gl_context, cull_textured=closed, samples=samples)
        self._free: dict[int, FreeSpaceGrid] = {}
        self.view_cache = None
        if view_cache is not None:
            keys = [k for k in cache_keys if k != "rgb" or backend == "opengl"]
            files = [self.scene.metadata.get("house_file"), self.scene.mesh_path, self.scene.semantic_mesh_path]
            self.view_cache = ViewCache(view_cache, files, width, height, hfov_deg, backend, keys,
                                        samples=samples if backend == "opengl" else 0)

    def camera(self, pose: Pose, pitch: float = 0.0) -> Camera:
        return Camera(pose.position, pose.yaw, pitch, self.hfov_deg, self.width, self.height)

    def render(self, pose: Pose, pitch: float = 0.0) -> dict[str, np.ndarray]:
        """rgb (opengl backend only), depth and semantic for a camera pose."""
        if self.view_cache is not None:
            return self.view_cache.get(pose, pitch, lambda: self._render(pose, pitch))
        return self._render(pose, pitch)

    def _render(self, pose: Pose, pitch: float) -> dict[str, np.ndarray]:
        camera = self.camera(pose, pitch)
        if self.renderer is not None:
            return self.renderer.render(camera)
        return self.raycaster.render(camera)

    def free_space(self, room_id: int) -> FreeSpaceGrid:
        if room_id not in self._free:
            room = self.scene.room(room_id)
            nearby = [o for o in self.scene.objects if room.box.contains(o.position, tol=1.0)]
            self._free[room_id] = compute_free_space(self.raycaster, room, objects=nearby)
        return self._free[room_id]

    def sample_poses(self, room_id: int, rng: np.random.Generator, max_poses: int = 100,
                     camera_height: float = 1.5) -> list[Pose]:
        """The paper's poses; a room with no free cell gets one pose at its centre."""
        poses = sample_camera_poses(self.free_space(room_id), rng, max_poses, camera_height)
        if not poses:
            room = self.scene.room(room_id)
            x, y = room.box.center[:2]
            poses = [Pose(float(x), float(y), room.floor_z + camera_height, float(rng.uniform(0, 2 * math.pi)))]
        return poses

    def close(self):
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
