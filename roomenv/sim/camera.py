"""Pinhole camera in a z-up world: position, yaw (0 looks along +x, counter-clockwise), pitch."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from roomenv.errors import ConfigError


@dataclass(frozen=True)
class Camera:
    position: tuple[float, float, float]
    yaw: float = 0.0
    pitch: float = 0.0
    hfov_deg: float = 90.0
    width: int = 224
    height: int = 224

    def __post_init__(self):
        if self.width < 1 or self.height < 1:
            raise ConfigError(f"camera resolution must be positive, got {self.width}x{self.height}")
        if not 1.0 <= self.hfov_deg <= 170.0:
            raise ConfigError(f"camera hfov_deg must be within [1, 170], got {self.hfov_deg}")

    @property
    def vfov(self) -> float:
        return 2 * math.atan(math.tan(math.radians(self.hfov_deg) / 2) * self.height / self.width)

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors in the world frame."""
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        forward = np.array([cp * math.cos(self.yaw), cp * math.sin(self.yaw), sp])
        right = np.array([math.sin(self.yaw), -math.cos(self.yaw), 0.0])
        up = np.cross(right, forward)
        return right, up, forward

    def view_matrix(self) -> np.ndarray:
        right, up, forward = self.axes()
        rotation = np.stack([right, up, -forward])
        view = np.eye(4)
        view[:3, :3] = rotation
        view[:3, 3] = -rotation @ np.asarray(self.position, dtype=np.float64)
        return view

    def projection_matrix(self, near: float = 0.01, far: float = 100.0) -> np.ndarray:
        tx = math.tan(math.radians(self.hfov_deg) / 2)
        ty = math.tan(self.vfov / 2)
        return np.array([
            [1 / tx, 0, 0, 0],
            [0, 1 / ty, 0, 0],
            [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
            [0, 0, -1, 0],
        ])

    def image_plane(self) -> tuple[np.ndarray, np.ndarray]:
        """(right, up) offsets of the pixel centres on the image plane one unit ahead, (H, W) each
        (read-only; computed once per field of view and resolution)."""
        return _image_plane(self.hfov_deg, self.width, self.height)

    def depth_offsets(self, depth: np.ndarray, where: np.ndarray | None = None) -> list[np.ndarray]:
        """The world-frame offsets (x, y, z, metres) from the camera of the 3-D points that depth pixels
        show: of every pixel, (H, W) each, or of the pixels where ``where`` is true, 1-D each."""
        depth = np.asarray(depth, np.float32)
        grid_x, grid_y = self.image_plane()
        if where is not None:
            depth, grid_x, grid_y = depth[where], grid_x[where], grid_y[where]
        return [depth * (grid_x * r + grid_y * u + f) for r, u, f in zip(*self.axes())]

    def pixel_rays(self) -> np.ndarray:
        """World-frame ray directions through pixel centres, (H, W, 3), with unit forward component."""
        right, up, forward = self.axes()
        grid_x, grid_y = self.image_plane()
        return grid_x[..., None] * right + grid_y[..., None] * up + forward


@functools.lru_cache(maxsize=16)
def _image_plane(hfov_deg: float, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    tx = math.tan(math.radians(hfov_deg) / 2)
    ty = math.tan(2 * math.atan(tx * height / width) / 2)   # tan(vfov / 2), computed as Camera.vfov is
    xs = (2 * (np.arange(width) + 0.5) / width - 1) * tx
    ys = (1 - 2 * (np.arange(height) + 0.5) / height) * ty
    grids = np.meshgrid(xs, ys)
    for grid in grids:
        grid.setflags(write=False)
    return tuple(grids)
