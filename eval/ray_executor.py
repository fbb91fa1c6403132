"""``roomenv bench --workers N [--ray-address ADDR]``: a benchmark's heavy steps as Ray tasks.

Episode collection (rendering every evaluation view), training-view rendering and per-room
scoring run as tasks, one scene per task (language-only sources: chunks of rooms), at most N at a
time. Every task builds the benchmark's env from the same keyword arguments (once per worker
process, which also creates the worker's own EGL context: nothing is forked after rendering) and
writes views to the file-based view cache (atomic writes: safe for many workers on a shared file
system), so results equal the serial run's: the same rooms, poses, views and answers. Trainable
agents fit in the driver; the fitted agent goes to the workers once (``ray.put``) to score.
A worker that dies has its tasks retried (Ray's task retries, ``MAX_RETRIES``).

Without an address Ray starts on this machine with N CPUs; ``--ray-address auto`` or
``HOST:PORT`` joins a cluster started with ``ray start --head``.
"""

from __future__ import annotations

import json
import os
import socket

from tqdm.auto import tqdm

from eval import execution
from roomenv.cache import cache_dir
from roomenv.errors import ConfigError, RoomenvError

MAX_RETRIES = 3
#: tests only: a path; the first task to create this file kills its own worker process
FAULT_ENV = "ROOMENV_TEST_KILL_WORKER_ONCE"


class RayClusterError(RoomenvError, ConnectionError):
    """A Ray cluster that cannot be reached or started."""


_ENVS: dict[str, object] = {}


def worker_env(kwargs: dict):
    """The benchmark env of these arguments, built once per worker process."""
    key = json.dumps(kwargs, sort_keys=True, default=str)
    if key not in _ENVS:
        import gymnasium as gym

        import roomenv  # noqa: F401  (registers the envs)

        _ENVS[key] = gym.make(execution.ENV_ID, **{**kwargs, "progress": False})
    return _ENVS[key]


def _maybe_die():
    path = os.environ.get(FAULT_ENV)
    if path:
        try:
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return
        os._exit(1)   # as if the machine went away mid-task


def collect_task(kwargs: dict, indices: list[int], need_images: bool) -> list[dict]:
    _maybe_die()
    return execution.collect_rooms(worker_env(kwargs), indices, need_images)


def render_task(kwargs: dict, indices: list[int]) -> list[int]:
    _maybe_die()
    return execution.render_rooms(worker_env(kwargs), indices)


def score_task(agent, kwargs: dict, episodes: list[dict], reads_views: bool):
    _maybe_die()
    env = worker_env(kwargs) if reads_views else None
    return execution.score_rooms(agent, env, episodes, reads_views)


def check_reachable(address: str, timeout: float = 5.0):
    """A one-line error now for a cluster address nothing answers at (Ray itself retries for minutes)."""
    if address in ("auto", "local"):
        return
    host_port = address.split("://", 1)[-1]
    host, _, port = host_port.rpartition(":")
    if not host or not port.isdigit():
        raise RayClusterError(f"--ray-address {address!r}: expected 'auto' or HOST:PORT (ray://HOST:PORT for Ray Client)")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as error:
        raise RayClusterError(f"cannot reach the Ray cluster at {address}: {error.strerror or error}") from None


class RayExecutor:
    """The benchmark's heavy steps as Ray tasks, at most ``workers`` at a time."""

    def __init__(self, workers: int, address: str | None = None, progress: bool = True):
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ConfigError(f"workers must be a positive integer, got {workers!r}")
        try:
            import ray
        except ImportError:
            raise ConfigError("--workers needs Ray: pip install 'roomenv[ray]' (or pip install ray)") from None
        self.ray, self.workers, self.progress = ray, workers, progress
        self.started = not ray.is_initialized()
        if self.started:
            env_vars = {"ROOMENV_CACHE": str(cache_dir())}
            if os.environ.get(FAULT_ENV):
                env_vars[FAULT_ENV] = os.environ[FAULT_ENV]
            options = dict(include_dashboard=False, log_to_driver=False, configure_logging=False,
                           runtime_env={"env_vars": env_vars})
            if address:
                check_reachable(address)
                options["address"] = address
            else:
                options["num_cpus"] = workers
            try:
                ray.init(**options)
            except (ConnectionError, RuntimeError, ValueError) as error:
                raise RayClusterError(f"cannot start or join Ray ({address or 'local'}): "
                                      f"{str(error).splitlines()[0] if str(error) else type(error).__name__}") from None
        remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)
        self._collect, self._render, self._score = remote(collect_task), remote(render_task), remote(score_task)

    def _run(self, tasks: list[tuple], function, desc: str, sizes: list[int]) -> list:
        """Submit tasks (argument tuples) keeping at most ``workers`` in flight; results in order."""
        ray, results, pending = self.ray, [None] * len(tasks), {}
        with tqdm(total=sum(sizes), desc=desc, disable=not self.progress) as bar:
            queue = list(enumerate(tasks))
            while queue or pending:
                while queue and len(pending) < self.workers:
                    i, arguments = queue.pop(0)
                    pending[function.remote(*arguments)] = i
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    i = pending.pop(ref)
                    results[i] = ray.get(ref)   # re-raises a task's error (after its retries)
                    bar.update(sizes[i])
        return results

    @staticmethod
    def by_scene(records, indices) -> list[list[int]]:
        """Record indices grouped by scene, in first-appearance order (one task per scene)."""
        groups: dict[str, list[int]] = {}
        for index in indices:
            groups.setdefault(records[index].scene_id, []).append(index)
        return list(groups.values())

    def _groups(self, env, indices) -> list[list[int]]:
        records = env.unwrapped.records
        if all(r.has_mesh for r in records):
            return self.by_scene(records, indices)
        indices = list(indices)   # language-only rooms: a few chunks per worker
        size = max(1, -(-len(indices) // (4 * self.workers)))
        return [indices[i:i + size] for i in range(0, len(indices), size)]

    def collect_episodes(self, env, env_kwargs: dict, need_images: bool) -> list[dict]:
        groups = self._groups(env, range(len(env.unwrapped.records)))
        parts = self._run([(env_kwargs, g, need_images) for g in groups], self._collect, "episodes",
                          [len(g) for g in groups])
        episodes = {e["index"]: e for part in parts for e in part}
        return [episodes[i] for i in range(len(env.unwrapped.records))]

    def render_views(self, env, env_kwargs: dict, indices: list[int]) -> list[int]:
        groups = self._groups(env, indices)
        parts = self._run([(env_kwargs, g) for g in groups], self._render, "training views", [len(g) for g in groups])
        counts = {i: c for g, part in zip(groups, parts) for i, c in zip(g, part)}
        return [counts[i] for i in indices]

    def score(self, agent, env, env_kwargs: dict, episodes, reads_views: bool):
        position = {e["index"]: n for n, e in enumerate(episodes)}
        groups = self._groups(env, [e["index"] for e in episodes])
        agent_ref = self.ray.put(agent)
        parts = self._run([(agent_ref, env_kwargs, [episodes[position[i]] for i in g], reads_views) for g in groups],
                          self._score, agent.name, [len(g) for g in groups])
        scores = [None] * len(episodes)
        seconds, n_images = 0.0, 0
        for group, (group_scores, group_seconds, group_images) in zip(groups, parts):
            for i, room in zip(group, group_scores):
                scores[position[i]] = room
            seconds += group_seconds
            n_images += group_images
        return scores, seconds, n_images

    def close(self):
        if self.started and self.ray.is_initialized():
            self.ray.shutdown()
