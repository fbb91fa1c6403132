"""Mutation check: put small deliberate bugs ("mutants") into the code one at a time and see which
test catches each. A mutant no test catches is a hole in the suite.

    .venv/bin/python scripts/mutation_check.py            # every mutant, its own test files (over an hour)
    PYTEST_ADDOPTS="-n 2" .venv/bin/python scripts/mutation_check.py 8 34   # some, each run on 2 workers
    .venv/bin/python scripts/mutation_check.py --full     # every mutant against the whole suite

Each mutant replaces one exact snippet of one file (restored afterwards, also on Ctrl-C). Exit code
1 when a mutant survives. Add a mutant here when a review finds a bug the suite missed.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: (what the bug is, file, original snippet, mutated snippet, test files that should catch it)
MUTANTS = [
    ("per-class accuracy over classes with no true room", "eval/metrics.py",
     "if totals[i] > 0}", "if totals[i] >= 0}", ["tests/test_bench.py"]),
    ("free space keeps 0.1 m from surfaces, not the agent's 0.25 m", "roomenv/sim/freespace.py",
     "AGENT_RADIUS = 0.25", "AGENT_RADIUS = 0.1", ["tests/test_sim.py"]),
    ("free space keeps 0.4 m from surfaces", "roomenv/sim/freespace.py",
     "AGENT_RADIUS = 0.25", "AGENT_RADIUS = 0.4", ["tests/test_sim.py"]),
    ("statistical ignores k", "agents/statistical.py",
     "select(self.object_names(obs), self.k)", "select(self.object_names(obs), None)", ["tests/test_agents.py"]),
    ("zero-shot-lm ignores calibrate", "agents/zero_shot_lm.py",
     "            if self.calibrate:", "            if False:", ["tests/test_agents.py"]),
    ("zero-shot-lm proxy entropy is a constant", "agents/zero_shot_lm.py",
     "self._proxy_entropy[name] = float(-(p * np.log(p + 1e-12)).sum())", "self._proxy_entropy[name] = 1.0",
     ["tests/test_agents.py"]),
    ("graphsage without object-object links", "agents/graphsage.py",
     "adjacency[1:n + 1, 1:n + 1] = close", "adjacency[1:n + 1, 1:n + 1] = 0", ["tests/test_agents.py"]),
    ("active env moves backwards", "roomenv/envs/active.py",
     "x = pose.x + self.forward_step * math.cos(pose.yaw)", "x = pose.x - self.forward_step * math.cos(pose.yaw)",
     ["tests/test_envs.py"]),
    ("active env steps 0.5 m", "roomenv/envs/active.py",
     "forward_step: float = 0.25", "forward_step: float = 0.5", ["tests/test_envs.py"]),
    ("poses depend on the episode order", "roomenv/envs/base.py",
     "return np.random.default_rng([self._pose_seed, key])", "return self.np_random", ["tests/test_envs.py"]),
    ("shuffle ignored", "roomenv/envs/base.py",
     "self.np_random.permutation(len(self.records)) if self.shuffle", "self.np_random.permutation(len(self.records)) if False",
     ["tests/test_envs.py"]),
    (".house P line region0_index unchecked", "roomenv/scene/house_file.py",
     '        _check_index(line, "region0_index", r0, rooms)\n', "", ["tests/test_house_file.py"]),
    (".house S line region unchecked", "roomenv/scene/house_file.py",
     '        _check_index(line, "region_index", region, rooms)\n        surfaces[',
     "        surfaces[", ["tests/test_house_file.py"]),
    ("misplaced object goes to the largest region", "roomenv/scene/house_file.py",
     "best = min(containing, key=", "best = max(containing, key=", ["tests/test_house_file.py"]),
    ("camera pitch sign flipped", "roomenv/sim/camera.py",
     "cp * math.sin(self.yaw), sp])", "cp * math.sin(self.yaw), -sp])", ["tests/test_sim.py"]),
    ("render --views 0 accepted", "eval/render_cli.py",
     'options.integer("--views", args.views, 1, 100)', 'options.integer("--views", args.views, 0, 100)',
     ["tests/test_cli.py", "tests/test_hostile_input.py"]),
    ("mp3d test split overlaps val", "roomenv/rooms.py",
     '"test": (0.6, 1.0)', '"test": (0.5, 1.0)', ["tests/test_envs.py"]),
    ("GraphSage network is a local class again (unpicklable)", "agents/graphsage.py",
     "        return SageNetwork(len(self.object_vocabulary), self.hidden, len(self.room_labels), self.dropout)",
     "        class Local(SageNetwork):\n            pass\n\n"
     "        return Local(len(self.object_vocabulary), self.hidden, len(self.room_labels), self.dropout)",
     ["tests/test_agent_persistence.py"]),
    ("objects multi-hot cut to max_objects again", "roomenv/envs/base.py",
     "        names = record.object_labels[self.label_space]\n        if \"objects\"",
     "        names = record.object_labels[self.label_space][: self.max_objects]\n        if \"objects\"",
     ["tests/test_hostile_input.py"]),
    (".house header counts unchecked", "roomenv/scene/house_file.py",
     "    _check_header_counts(name, header, by_kind)\n", "", ["tests/test_hostile_input.py"]),
    ("Sweet Home 3D surface textures upside down", "roomenv/scene/sh3d/materials.py",
     "return np.column_stack([u, -v]).astype(np.float32)", "return np.column_stack([u, v]).astype(np.float32)",
     ["tests/test_sh3d.py"]),
    ("Sweet Home 3D furniture textures drawn in their mean colour again", "roomenv/scene/sh3d/models.py",
     "        if image is not None and uv is not None:", "        if False:",
     ["tests/test_sh3d.py"]),
    ("Sweet Home 3D piece textures not run on over the top", "roomenv/scene/sh3d/models.py",
     "up = (y - lo[1]) * scale[1] + (hi[2] - z) * scale[2]", "up = (y - lo[1]) * scale[1]",
     ["tests/test_sh3d.py"]),
    ("Sweet Home 3D piece textures cover window panes", "roomenv/scene/sh3d/models.py",
     "if piece_paint is not None and not name.startswith(WINDOW_PANE_PREFIX):", "if piece_paint is not None:",
     ["tests/test_sh3d.py"]),
    ("objects seen through a doorway count as in the room", "roomenv/envs/base.py",
     "if not hot[label] and not seen_through_opening(counted & (semantic == object_id), horizontal, above):",
     "if not hot[label]:", ["tests/test_envs.py"]),
    ("an opening's wall may be farther than the object", "roomenv/sim/openings.py",
     "above[tops, columns] < median - MARGIN_M", "above[tops, columns] < median + MARGIN_M",
     ["tests/test_openings.py"]),
    ("logreg-in-room reads every label seen", "agents/in_room_objects.py",
     "(hot_and_nearness * (in_room > 0) * (hot_and_nearness[0] > 0))", "(hot_and_nearness * (hot_and_nearness[0] > 0))",
     ["tests/test_in_room_objects.py"]),
    ("gps: left and right swapped", "roomenv/envs/active.py",
     "gps = np.array([cos * dx + sin * dy, -sin * dx + cos * dy]", "gps = np.array([cos * dx + sin * dy, sin * dx - cos * dy]",
     ["tests/test_envs.py"]),
    ("top-down map turns the wrong way", "roomenv/wrappers/top_down_map.py",
     'camera = Camera((forward, left, base.camera_height), float(observation["compass"][0])',
     'camera = Camera((forward, left, base.camera_height), -float(observation["compass"][0])',
     ["tests/test_envs.py"]),
    ("a built-in house is written in place, where another process may read it half-written", "roomenv/scene/builtin.py",
     "written = write_generated(house, staging)", "written = write_generated(house, directory.parent)",
     ["tests/test_cache.py"]),
    ("a cache file's temporary is left behind when writing fails", "roomenv/cache.py",
     "    except BaseException:\n        Path(temporary).unlink(missing_ok=True)\n        raise",
     "    except BaseException:\n        raise", ["tests/test_cache.py"]),
    ("a negative regularisation strength C passes the option check", "agents/__init__.py",
     'if (option == "C" or option.endswith("_C")) and not value > 0:',
     'if (option == "C" or option.endswith("_C")) and value < 0:', ["tests/test_agents.py"]),
    ("a Sweet Home 3D level of negative height is read (rooms' boxes upside down)", "roomenv/scene/sh3d/archive.py",
     '_positive(element, "height", where, wall_height))', '_float(element, "height", where, wall_height))',
     ["tests/test_sh3d.py", "tests/test_fuzz_readers.py"]),
    ("a PPO model is evaluated with another belief than it was trained with", "eval/policy_belief.py",
     "    if trained != given:", "    if trained != given and False:", ["tests/test_policies.py"]),
    ("a view belief keeps old views' scores after something new is seen", "roomenv/wrappers/belief.py",
     "            self._view_scores, self._seen_key = {}, seen_key", "            self._seen_key = seen_key",
     ["tests/test_policies.py"]),
    ("the belief's turns in place end at the policies' max_steps", "eval/policy_eval.py",
     '**env_kwargs, "max_steps": TURNING_MAX_STEPS})', '**env_kwargs})', ["tests/test_policies.py"]),
    ("a PPO run's unreadable training.json is taken for one that names no belief", "agents/policy_run.py",
     "        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as error:\n",
     "        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as error:\n            return None\n",
     ["tests/test_policies.py"]),
    ("--train-houses is ignored: PPO trains in the built-in split", "eval/policy_cli.py",
     "    houses = {} if args.train_houses is None else", "    houses = {} if True else",
     ["tests/test_policies.py"]),
    ("--train-houses reads its houses only in the training processes", "eval/policy_belief.py",
     '    gym.make(ENV_ID, split="all", progress=False, **houses).close()', "    pass", ["tests/test_policies.py"]),
    ("a paired comparison pairs episodes of different rooms or start poses", "eval/paired.py",
     "        if any(one.get(key) != other.get(key) for key in EPISODE_KEY):", "        if False:",
     ["tests/test_paired.py"]),
    ("fused trains its objects expert on every label seen, whatever option objects says", "agents/fused.py",
     "            features = self.object_expert.features(obs)", "            features = self.multi_hot(obs)",
     ["tests/test_image_agents.py"]),
    ("fused keeps one depth term for every view", "agents/fused.py",
     "keys = [(number, *(image_digest(o[k]) for k in expert.needs)) for o in observations]",
     "keys = [(number,) for o in observations]", ["tests/test_image_agents.py"]),
    ("policy compare pairs episodes that do not say which they are by their place", "eval/policy_tables.py",
     '{"correct", "steps", "return", *EPISODE_KEY} <= set(episode)', '{"correct", "steps", "return"} <= set(episode)',
     ["tests/test_paired.py"]),
    ("a scene graph's object positions are not checked", "roomenv/scene/dsg.py",
     'position = _coordinates(attributes.position, where, "position")', "position = _vector(attributes.position)",
     ["tests/test_dsg.py"]),
    ("an agent's float option may be infinite", "agents/__init__.py",
     "if not np.isfinite(value):   # JSON options", "if False:   # JSON options", ["tests/test_agents.py"]),
    ("policy eval takes any JSON object beside a model for its run's record", "agents/policy_run.py",
     'if not isinstance(record, dict) or not {"algo", "env"} <= set(record):', "if not isinstance(record, dict):",
     ["tests/test_policies.py"]),
    ("policy eval takes any --belief-file for a model's own belief", "eval/policy_belief.py",
     '            if sha256 != trained["sha256"]:', "            if False:", ["tests/test_policies.py"]),
    ("policy train --belief-file saves the loaded belief again (other bytes than the file given)",
     "eval/policy_cli.py", "        sha = run.copy_belief(args.belief_file)", "        sha = run.save_belief(belief)",
     ["tests/test_policies.py"]),
    ("policy eval of a run's model trains the default belief instead of reading the run's own",
     "eval/policy_belief.py", "    if not training_flags(args) and models:", "    if False:", ["tests/test_policies.py"]),
    ("a run's belief file changed after training is used", "agents/policy_run.py",
     "        if actual != expected:", "        if False:", ["tests/test_policy_run.py", "tests/test_policies.py"]),
    ("a run's ill-typed env settings are read as settings", "agents/policy_run.py",
     "            return None   # not what policy train writes: read as no record", "            pass",
     ["tests/test_policy_run.py"]),
    ("policy eval of a run's model ignores the run's env settings", "eval/policy_cli.py",
     "    trained = next((s for s in (PolicyRun.of_model(path).env_settings() for path in zips) if s), None)",
     "    trained = None", ["tests/test_policies.py"]),
    ("security: Agent.load unpickles a pickled agent file", "agents/agent_file.py",
     "    if head[:1] == PICKLE_MAGIC:\n", "    if head[:1] == PICKLE_MAGIC:\n        __import__('pickle').loads(path.read_bytes())\n",
     ["tests/test_agent_persistence.py"]),
    ("security: an SB3 zip's pickled clip_range is unpickled", "agents/model_zip.py",
     '"clip_range": _schedule(spaces, "clip_range", 0.2),', "", ["tests/test_untrusted_files.py"]),
    ("security: a home's model path may leave its resources folder", "roomenv/scene/sh3d/archive.py",
     "return target if target.is_relative_to(root) and target != root else None", "return target",
     ["tests/test_untrusted_files.py"]),
    ("paired: one pair's standard error taken as 1", "eval/paired.py",
     "/ (n - 1) if n > 1 else 0.0", "/ (n - 1) if n > 1 else 1.0", ["tests/test_paired.py"]),
    ("metrics: a view's other right answers not credited", "eval/metrics.py",
     'return predicted if predicted in room.get("labels", ()) else room["label"]', 'return room["label"]',
     ["tests/test_metrics.py"]),
    ("Sweet Home 3D pieces turned the wrong way", "roomenv/scene/sh3d/models.py",
     "    plan_x = piece.x / 100 + local[:, 0] * cos - local[:, 2] * sin",
     "    plan_x = piece.x / 100 + local[:, 0] * cos + local[:, 2] * sin", ["tests/test_sh3d_geometry.py"]),
    ("Sweet Home 3D modelMirrored ignored", "roomenv/scene/sh3d/models.py",
     "        local[:, 0] *= -1", "        pass", ["tests/test_sh3d_geometry.py"]),
    ("a Sweet Home 3D piece lands in another level's room with the same polygon", "roomenv/scene/sh3d/home.py",
     "if lid == level[0] and poly.covers(point)", "if poly.covers(point)", ["tests/test_sh3d_geometry.py"]),
    ("a scene graph's object without a room edge goes to the largest of nested room boxes", "roomenv/scene/dsg.py",
     "                   key=lambda item: item[0])", "                   key=lambda item: -item[0])", ["tests/test_dsg.py"]),
    ("name mapping: an acronym before a word stays one word (TVStand -> tvstand)", "roomenv/name_mapping.py",
     r'name = re.sub(r"(?<=[a-z])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", " ", str(name))',
     r'name = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", str(name))', ["tests/test_name_mapping.py"]),
    ("name mapping: a caller's embedding threshold is ignored", "roomenv/name_mapping.py",
     "        if score < threshold:", "        if score < EMBEDDING_THRESHOLD:", ["tests/test_name_mapping.py"]),
    ("name mapping: NameMapper drops its threshold", "roomenv/name_mapping.py",
     "place_object_name(name, self.label_space, self.embedding, self.threshold)",
     "place_object_name(name, self.label_space, self.embedding)", ["tests/test_name_mapping.py"]),
    ("greedy measures the way ahead over the whole view", "agents/policies.py",
     "        return float(np.median(depth[h // 3: 2 * h // 3, w // 3: 2 * w // 3]))",
     "        return float(np.median(depth))", ["tests/test_policies.py"]),
    ("greedy turns the long way round to the deepest heading", "agents/policies.py",
     "            turns = best if best <= self.n_turns // 2 else best - self.n_turns", "            turns = best",
     ["tests/test_policies.py"]),
    ("SB3Observation: padded object labels clipped into label 0", "roomenv/wrappers/sb3.py",
     "converted[key] = spaces.Box(-1.0, float(space.high.max())", "converted[key] = spaces.Box(0.0, float(space.high.max())",
     ["tests/test_envs.py"]),
    ("a wall's part below a window left out", "roomenv/scene/wall_openings.py",
     "(a, b, 0.0, bottom), ", "", ["tests/test_wall_openings.py"]),
    ("vertices that share a hash taken as equal unchecked", "roomenv/sim/renderer.py",
     "        if np.array_equal(words[first][index], words):", "        if True:", ["tests/test_sim.py"]),
    ("multisampled colour read unresolved", "roomenv/sim/renderer.py",
     "        self.ctx.copy_framebuffer(single, multi)\n", "        self.ctx.copy_framebuffer(single, multi) if attachment else None\n",
     ["tests/test_sim.py"]),
    ("layout: a piece may share volume with one placed before it", "roomenv/scene/floor_plan.py",
     "        if not inside or any(_interpenetrate(p, q) for q in self.placed):", "        if not inside:",
     ["tests/test_procedural.py"]),
    ("layout: a hung piece's wall is the first one its footprint reaches, not the one behind it",
     "roomenv/scene/floor_plan.py", "return next((w for w in self._walls_reached(p) if w[:2] == behind), None)",
     "return next(iter(self._walls_reached(p)), None)", ["tests/test_procedural.py"]),
    ("layout: chairs at a table's -y edge face away from it", "roomenv/scene/room_layout.py",
     "ty1 + gap\n            return (x, y), (math.pi if side == 0 else 0.0), 0.0",
     "ty1 + gap\n            return (x, y), (0.0 if side == 0 else math.pi), 0.0",
     ["tests/test_procedural.py"]),
    ("layout: curtains refused beside the window they frame", "roomenv/scene/floor_plan.py",
     'skip_windows=kind == "curtain")', "skip_windows=False)", ["tests/test_procedural.py"]),
    ("free space keeps pockets walled off by furniture", "roomenv/sim/freespace.py",
     "    free = largest_region(floor & ~blocked)", "    free = floor & ~blocked", ["tests/test_sim.py"]),
    ("layout: furniture may wall off a pocket of standing room", "roomenv/scene/floor_plan.py",
     "        return ndimage.label(cells, structure=np.ones((3, 3), bool))[1] <= 1", "        return True",
     ["tests/test_procedural.py"]),
    ("bake: split triangles take the ids in the wrong order", "roomenv/scene/light_bake.py",
     "np.repeat(ids[long], 4)", "np.tile(ids[long], 4)", ["tests/test_light_bake.py"]),
    ("bake: a surface's side flipped wherever the other side is more open", "roomenv/scene/light_bake.py",
     "    flip = (front < CLOSED) & (back > front)", "    flip = back > front",
     ["tests/test_light_bake.py"]),
    ("bake: a Sweet Home 3D light's power ignored", "roomenv/scene/light_bake.py",
     'POWER["lamp"] * float(powers[obj.id]) / 0.5', 'POWER["lamp"]', ["tests/test_sh3d.py"]),
    ("imported homes never baked", "roomenv/scene/sh3d/home.py",
     "    if not bake_enabled():\n        return ImportedHome", "    if True:\n        return ImportedHome",
     ["tests/test_sh3d.py"]),
    ("compass: a heading just under pi comes out as float32 pi", "roomenv/envs/active.py",
     "np.clip(np.array([heading], dtype=np.float32), -_PI_BELOW, _PI_BELOW)", "np.array([heading], dtype=np.float32)",
     ["tests/test_envs.py"]),
    ("bake: a surface modelled twice judged at its twin", "roomenv/scene/light_bake.py",
     "    if len(twinned):", "    if False:", ["tests/test_light_bake.py"]),
    ("bake: a twinned surface's rays start inside its twin", "roomenv/scene/light_bake.py",
     "    start[twinned] = TWIN\n", "", ["tests/test_light_bake.py"]),
    ("materials: a paint is one flat colour", "roomenv/scene/materials.py",
     "grey = np.asarray(material.tint, dtype=np.float64) * brightness / max(brightness.mean(), 1.0)",
     "grey = np.broadcast_to(np.asarray(material.tint, dtype=np.float64), grey.shape)", ["tests/test_materials.py"]),
    ("materials: a wainscot's wall not cut at its height", "roomenv/scene/procedural.py",
     "        if band_top is not None and bottom < band_top < top:", "        if False:", ["tests/test_materials.py"]),
    ("materials: paintings upside down", "roomenv/scene/procedural.py",
     "(hi[2] - v[:, 2]) / size[2]", "(v[:, 2] - lo[2]) / size[2]", ["tests/test_materials.py"]),
    ("materials: the paintings' licences left out of the metadata", "roomenv/scene/procedural.py",
     '        entry = materials.painting_source(mesh.metadata["painting"])\n        sources[entry["texture"]] = entry\n',
     "        pass\n", ["tests/test_materials.py"]),
    ("depth benchmark: rounding excuses any answer, met or not", "benchmarks/bench_depth_agreement.py",
     "found |= (ids == want_id) & (np.abs(depth - want_depth) <= 0.01)", "found |= ids >= -1", ["tests/test_sim.py"]),
    ("materials: textures one repeat a metre whatever their size", "roomenv/scene/procedural.py",
     "uv_scale=materials.texture_scale(material)", "uv_scale=1.0", ["tests/test_materials.py"]),
    ("depth benchmark: rounding probes only the centre", "benchmarks/bench_depth_agreement.py",
     "if i * i + j * j <= 25]", "if i * i + j * j <= 0]", ["tests/test_sim.py"]),
    ("furniture: texture coordinates out of step with the decimated vertices", "roomenv/scene/furniture.py",
     "new_uv[mapping[first]] = uv[first]", "new_uv[:len(first)] = uv[first]", ["tests/test_procedural.py"]),
    ("furniture: a texture's transparent pixels drawn black", "roomenv/scene/furniture.py",
     "rgba[..., :3] * alpha + ground * (1 - alpha)", "rgba[..., :3] * alpha", ["tests/test_procedural.py"]),
    ("renderer: double-sided textured parts culled like the architecture", "roomenv/sim/renderer.py",
     "0 if part.texture is None else 2 if part.double_sided else 1", "0 if part.texture is None else 1",
     ["tests/test_sim.py"]),
    ("renderer: one ring, nothing occlusion-culled", "roomenv/sim/renderer.py",
     "OCCLUDER_RINGS = (2.0, 4.0, 8.0, np.inf)", "OCCLUDER_RINGS = (np.inf,)", ["tests/test_sim.py"]),
    ("renderer: the textured architecture drawn whole before any culling", "roomenv/sim/renderer.py",
     "            ring = pending & (distance <= radius)\n",
     "            ring = pending & ((distance <= radius) | self.chunk_textured)\n", ["tests/test_sim.py"]),
    ("sh3d: an imported model's textured part written single-sided", "roomenv/scene/sh3d/materials.py",
     'mesh.metadata["double_sided"] = bool(np.any(ids >= 0))', 'mesh.metadata["double_sided"] = False',
     ["tests/test_sh3d.py"]),
    ("glb: doubleSided not read back", "roomenv/scene/mesh.py",
     'part.double_sided = bool(getattr(visual.material, "doubleSided", False))', "pass", ["tests/test_sim.py"]),
    ("materials: the furniture textures' licences left out of the metadata", "roomenv/scene/procedural.py",
     '        entry = furniture.texture_source(key)\n        sources[entry["texture"]] = entry\n', "        pass\n",
     ["tests/test_materials.py"]),
    ("bake: open_sides gives the mesh's own normals, not the sides the bake lights", "roomenv/scene/light_bake.py",
     "    return side[shared]\n", "    return normals[first][shared]\n", ["tests/test_light_bake.py"]),
    ("ppo: SB3's default logger, an empty folder in the temp dir per run", "agents/ppo.py",
     "        model.set_logger(Logger(folder=None, output_formats=[]))\n", "", ["tests/test_policies.py"]),
]


def run_mutant(number: int, full: bool) -> tuple[str, float]:
    what, path, old, new, tests = MUTANTS[number - 1]
    file = REPO / path
    original = file.read_text()
    if original.count(old) != 1:
        return f"SNIPPET NOT FOUND once in {path} (update the mutant)", 0.0
    start = time.perf_counter()
    try:
        file.write_text(original.replace(old, new))
        command = [sys.executable, "-m", "pytest", "-x", "-q", "-rf", "-p", "no:cacheprovider",
                   *(["tests"] if full else tests)]
        run = subprocess.run(command, cwd=REPO, capture_output=True, text=True,
                             env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    finally:
        file.write_text(original)
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", run.stdout, flags=re.M)
    if run.returncode == 0:
        return "SURVIVED", time.perf_counter() - start
    return "caught by " + (failed[0] if failed else f"pytest exit {run.returncode}"), time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mutants", nargs="*", type=int, help="mutant numbers (default: all)")
    parser.add_argument("--full", action="store_true", help="run the whole suite for each mutant")
    args = parser.parse_args(argv)
    chosen = args.mutants or range(1, len(MUTANTS) + 1)
    survivors = 0
    for number in chosen:
        if not 1 <= number <= len(MUTANTS):
            parser.error(f"no mutant {number}; there are {len(MUTANTS)}")
        verdict, seconds = run_mutant(number, args.full)
        survivors += not verdict.startswith("caught")
        print(f"{number:>2}. {MUTANTS[number - 1][0]:<55} {verdict} ({seconds:.0f} s)", flush=True)
    print(f"{len(list(chosen)) - survivors} of {len(list(chosen))} mutants caught")
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
