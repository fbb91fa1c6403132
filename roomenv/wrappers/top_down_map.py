"""A top-down occupancy map built from the active env's depth camera and odometry."""

from __future__ import annotations


import gymnasium as gym
import numpy as np
from gymnasium import spaces

from roomenv import options
from roomenv.sim.camera import Camera
from roomenv.errors import ConfigError


MAX_MAP_CELLS = 4096   # cells a side of a TopDownMap: 16 MB


class TopDownMap(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Adds ``map``: a top-down occupancy map of what the camera has shown this episode, in the
    episode's start frame, built as a mapping policy builds one from a depth camera and odometry
    (the active env's ``depth``, ``gps`` and ``compass``; the head's pitch is the agent's own). Each
    depth pixel is a 3-D point; a point less than ``floor_band`` metres above the start's floor
    marks its cell free, one from there up to ``max_height`` marks it occupied (occupied stays), and
    higher ones (the ceiling) are left out.

    ``map[row, col]`` (uint8: 0 unknown, 1 free, 2 occupied) covers ``size_m`` x ``size_m`` metres
    in cells of ``cell_m``, the start at the centre, drawn as a plan: columns run along the start's
    forward axis, rows from its left (row 0) to its right, so the start faces right in the image."""

    UNKNOWN, FREE, OCCUPIED = 0, 1, 2

    def __init__(self, env: gym.Env, size_m: float = 12.0, cell_m: float = 0.1, floor_band: float = 0.1,
                 max_height: float = 2.0):
        gym.utils.RecordConstructorArgs.__init__(self, size_m=size_m, cell_m=cell_m, floor_band=floor_band,
                                                 max_height=max_height)
        gym.ObservationWrapper.__init__(self, env)
        missing = [k for k in ("depth", "gps", "compass") if k not in env.observation_space.spaces]
        if missing:
            raise ConfigError(f"TopDownMap reads depth and odometry: add {missing} to the active env's obs_keys")
        size_m = options.number("size_m", size_m, 0.1, 1000.0)
        self.cell_m = options.number("cell_m", cell_m, 0.01, 10.0)
        self.floor_band = options.number("floor_band", floor_band, 0.001, 10.0)
        self.max_height = options.number("max_height", max_height, self.floor_band, 100.0)
        self.n_cells = int(round(size_m / self.cell_m))
        if not 2 <= self.n_cells <= MAX_MAP_CELLS:
            raise ConfigError(f"TopDownMap's size_m / cell_m must give 2 to {MAX_MAP_CELLS} cells a side, got "
                              f"{size_m:g} / {self.cell_m:g} = {self.n_cells}")
        self.observation_space = spaces.Dict({**env.observation_space.spaces, "map": spaces.Box(
            0, self.OCCUPIED, (self.n_cells, self.n_cells), np.uint8)})
        self.map = np.zeros((self.n_cells, self.n_cells), np.uint8)

    def reset(self, **kwargs):
        self.map = np.zeros((self.n_cells, self.n_cells), np.uint8)
        return super().reset(**kwargs)

    def points(self, observation) -> np.ndarray:
        """The view's depth pixels as points in the start frame (forward, left, up from the floor)."""
        base = self.env.unwrapped
        depth = np.asarray(observation["depth"])
        forward, left = (float(v) for v in observation["gps"])
        camera = Camera((forward, left, base.camera_height), float(observation["compass"][0]), base.pitch,
                        base.hfov_deg, depth.shape[1], depth.shape[0])
        offsets = camera.depth_offsets(depth, depth > 0)
        return np.column_stack([position + offset for position, offset in zip(camera.position, offsets)]
                               ).astype(np.float32)

    def cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, inside) of points' cells."""
        cols = np.floor(points[:, 0] / self.cell_m).astype(np.int64) + self.n_cells // 2
        rows = self.n_cells // 2 - 1 - np.floor(points[:, 1] / self.cell_m).astype(np.int64)
        inside = (rows >= 0) & (rows < self.n_cells) & (cols >= 0) & (cols < self.n_cells)
        return rows, cols, inside

    def observation(self, observation):
        points = self.points(observation)
        rows, cols, inside = self.cells(points)
        height = points[:, 2]
        free = inside & (height < self.floor_band)
        occupied = inside & (height >= self.floor_band) & (height <= self.max_height)
        seen_free = np.zeros_like(self.map, bool)
        seen_free[rows[free], cols[free]] = True
        self.map[seen_free & (self.map == self.UNKNOWN)] = self.FREE
        self.map[rows[occupied], cols[occupied]] = self.OCCUPIED
        return {**observation, "map": self.map.copy()}
