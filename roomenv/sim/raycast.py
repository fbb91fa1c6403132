"""Embree ray-casting (trimesh + embreex): exact depth and object ids; the reference renderer."""

from __future__ import annotations

import numpy as np
import trimesh

from roomenv.scene.mesh import SceneMesh
from roomenv.sim.renderer import RendererError
from roomenv.sim.camera import Camera


class RayCaster:
    def __init__(self, mesh: SceneMesh):
        vertices, faces, self.face_ids = mesh.merged()
        self.mesh = trimesh.Trimesh(np.ascontiguousarray(vertices, dtype=np.float64),
                                    np.ascontiguousarray(faces), process=False)
        try:
            from trimesh.ray.ray_pyembree import RayMeshIntersector
        except ImportError as error:  # pragma: no cover - embreex is a dependency
            raise RendererError("the ray-caster needs embreex: pip install embreex") from error
        self.intersector = RayMeshIntersector(self.mesh)
        self.normals = np.asarray(self.mesh.face_normals)

    def cast(self, origins: np.ndarray, directions: np.ndarray):
        """First hits: (triangle index or -1, distance along the ray direction's length units)."""
        origins = np.ascontiguousarray(origins, dtype=np.float64)
        directions = np.ascontiguousarray(directions, dtype=np.float64)
        tri, ray, locations = self.intersector.intersects_id(
            origins, directions, multiple_hits=False, return_locations=True)
        triangles = np.full(len(origins), -1, dtype=np.int64)
        distance = np.full(len(origins), np.inf)
        triangles[ray] = tri
        lengths = np.linalg.norm(directions[ray], axis=1)
        distance[ray] = np.linalg.norm(locations - origins[ray], axis=1) / lengths
        return triangles, distance

    def render(self, camera: Camera) -> dict[str, np.ndarray]:
        """depth (float32 metres along the optical axis, 0 = no hit) and semantic (int32 ids, -1)."""
        rays = camera.pixel_rays().reshape(-1, 3)   # forward component 1: distance == depth
        origins = np.broadcast_to(np.asarray(camera.position, dtype=np.float64), rays.shape)
        triangles, distance = self.cast(origins, rays)
        hit = triangles >= 0
        depth = np.where(hit, distance, 0.0).astype(np.float32)
        ids = np.where(hit, self.face_ids[np.maximum(triangles, 0)], -1).astype(np.int32)
        shape = (camera.height, camera.width)
        return {"depth": depth.reshape(shape), "semantic": ids.reshape(shape)}
