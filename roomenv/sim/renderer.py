"""Headless OpenGL renderer (moderngl on EGL): RGB, linear depth and object ids in one pass.

Runs on Mesa's llvmpipe on a CPU-only machine and on an NVIDIA GPU where its EGL driver is present.
Triangles are grouped into spatial chunks and each frame draws only the chunks inside the view
frustum, so million-triangle Matterport3D meshes stay usable. Chunks are drawn nearest first, in
rings of 2, 4 and 8 m from the camera and beyond. Before each ring after the first the depth drawn so
far is read back, and every chunk of the ring whose bounding box lies wholly behind that depth is
skipped (occlusion culling: walls, furniture and rooms behind nearer walls). Back faces of textured
parts are culled in roomenv's own houses (closed boxes), but for double-sided parts (furniture
models). Both cullings skip only triangles that could not pass the depth test, so the image is the
same as drawing everything.

With ``samples`` (multisampling, e.g. 4) colour is the mean of the samples in each pixel (smooth
edges), while depth and ids are written as integers and resolved to one sample's value, so they
stay exact: one surface's, never a blend of two.
"""

from __future__ import annotations

import os

import numpy as np

from roomenv.scene.mesh import MAX_TEXTURE_SIZE, SceneMesh
from roomenv.sim.camera import Camera
from roomenv.errors import ConfigError, RoomenvError

EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
CHUNK_SIZE = 1.0
OCCLUDER_RINGS = (2.0, 4.0, 8.0, np.inf)   # metres from the camera: chunks are drawn ring by ring, nearest first
OCCLUSION_TILE = 4        # pixels per side of the occluder depth tiles
OCCLUSION_MARGIN = 1e-3   # a box is hidden when farther than the occluders' depth by this fraction
MAX_TEXTURE_BYTES = 256 * 2**20   # the texture array with its mipmaps; more layers get smaller ones
_CORNER_SIGNS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])

VERTEX_SHADER = """
#version 330
uniform mat4 mvp;
in vec3 in_position;
in vec2 in_uv;
in vec4 in_color;
in vec3 in_light;
in float in_layer;
in int in_id;
out vec3 v_world;
out vec2 v_uv;
out vec4 v_color;
out vec3 v_light;
flat out float v_layer;
flat out int v_id;
void main() {
    gl_Position = mvp * vec4(in_position, 1.0);
    v_world = in_position;
    v_uv = in_uv;
    v_color = in_color;
    v_light = in_light;
    v_layer = in_layer;
    v_id = in_id;
}
"""

FRAGMENT_SHADER = """
#version 330
#define EXPOSURE 1.3
uniform sampler2DArray tex;
uniform bool textured;  // a uniform, not a per-vertex test: llvmpipe then skips the sampling
in vec3 v_world;
in vec2 v_uv;
in vec4 v_color;
in vec3 v_light;
flat in float v_layer;
flat in int v_id;
layout(location = 0) out vec4 out_color;
layout(location = 1) out uvec2 out_depth_id;
void main() {
    vec3 base = textured ? texture(tex, vec3(v_uv, v_layer)).rgb : v_color.rgb;
    if (v_light.r >= 0.0) {
        // baked light (linear irradiance): albedo x light in linear RGB (gamma 2 for sRGB: a square and
        // a square root, which llvmpipe shades far faster than pow), tone-mapped, then back
        vec3 lit = base * base * v_light * EXPOSURE;
        out_color = vec4(sqrt(lit / (1.0 + lit)), 1.0);
    } else {
        vec3 normal = normalize(cross(dFdx(v_world), dFdy(v_world)));
        float shade = 0.6 + 0.25 * abs(normal.z) + 0.15 * abs(dot(normal, normalize(vec3(0.4, 0.7, 0.2))));
        out_color = vec4(base * shade, 1.0);
    }
    // perspective: clip w = distance along the view axis, and gl_FragCoord.w = 1 / w; as integers
    // (the float's bits), so that resolving the multisampled image picks one sample, never a blend
    out_depth_id = uvec2(floatBitsToUint(1.0 / gl_FragCoord.w), uint(v_id + 1));
}
"""


class RendererError(RoomenvError, RuntimeError):
    pass


#: the process that created an EGL context: a fork of it inherits Mesa's EGL state, which does
#: not survive fork() (a new context there hangs)
_EGL_PROCESS: int | None = None
FORK_ADVICE = ("this process was forked from one that had already rendered, and Mesa's EGL state does "
               "not survive fork(); create async vector envs with "
               "vector_kwargs={'context': 'spawn'} (or 'forkserver'), or make them before rendering")


def create_egl_context():
    global _EGL_PROCESS
    import moderngl

    if _EGL_PROCESS is not None and _EGL_PROCESS != os.getpid():
        raise RendererError(f"cannot start a headless EGL OpenGL context: {FORK_ADVICE}")
    try:
        context = moderngl.create_context(standalone=True, backend="egl")
        _EGL_PROCESS = os.getpid()
        return context
    except Exception as error:
        raise RendererError(
            f"cannot start a headless EGL OpenGL context ({error}). On Debian/Ubuntu install the Mesa "
            f"EGL libraries: apt-get install {EGL_PACKAGES}") from error


def texture_size(sizes: list[tuple[int, int]]) -> int:
    """The side of the texture array's square layers, one per textured part: the largest image's,
    at most MAX_TEXTURE_SIZE, halved (down to 16) while the array with its mipmaps (RGB, 4/3 of
    the base) would pass MAX_TEXTURE_BYTES - a home with hundreds of textures still fits."""
    size = min(max(max(s) for s in sizes), MAX_TEXTURE_SIZE)
    while size > 16 and len(sizes) * size * size * 3 * 4 / 3 > MAX_TEXTURE_BYTES:
        size //= 2
    return size


class Renderer:
    """Renders one SceneMesh; create one per scene and ``close()`` it (closing twice is safe).

    All parts go into one vertex buffer (textures into one texture array), sorted by spatial chunk,
    so a frame is a handful of draw calls over the visible chunks' index ranges.
    """

    def __init__(self, mesh: SceneMesh, width: int = 224, height: int = 224, ctx=None,
                 cull_textured: bool | None = None, occlusion_culling: bool = True,
                 chunk_size: float = CHUNK_SIZE, samples: int = 0):
        if chunk_size <= 0:
            raise ConfigError(f"chunk_size must be positive (metres), got {chunk_size}")
        if samples not in (0, 2, 4, 8):
            raise ConfigError(f"samples (multisampling) must be 0 (off), 2, 4 or 8, got {samples!r}")
        self.samples = samples
        self.width, self.height = width, height
        self.chunk_size = chunk_size
        self.occlusion_culling = occlusion_culling
        # back-face culling of textured parts but double-sided ones (furniture models): on for
        # roomenv's own houses (closed boxes), off for other meshes (Matterport3D's are not closed)
        self.cull_textured = bool(cull_textured) if cull_textured is not None else False
        self._own_ctx = ctx is None
        self.ctx = ctx or create_egl_context()
        ctx = self.ctx
        self.closed = False
        with ctx:  # make this context current: other contexts may exist in the process
            self._build(mesh)
        self.n_triangles = mesh.n_faces
        self.last_drawn = 0

    def _build(self, mesh: SceneMesh):
        ctx, width, height = self.ctx, self.width, self.height
        self.program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self._resources = [self.program]
        self._upload(mesh)
        size, samples = (width, height), self.samples
        # colour, and linear depth (a float's bits) beside object id + 1: one read for both
        self.color = ctx.renderbuffer(size, 4)
        self.depth_ids = ctx.renderbuffer(size, 2, dtype="u4")
        self._resources += [self.color, self.depth_ids]
        if samples:
            # drawn multisampled, then resolved into the single-sample buffers above: colour is the
            # samples' mean (anti-aliased edges), the integer depth and ids one sample's (exact)
            color_ms = ctx.renderbuffer(size, 4, samples=samples)
            depth_ids_ms = ctx.renderbuffer(size, 2, samples=samples, dtype="u4")
            zbuffer = ctx.depth_renderbuffer(size, samples=samples)
            self.fbo = ctx.framebuffer([color_ms, depth_ids_ms], zbuffer)
            # one framebuffer per attachment, resolve source and target, so each blit is attachment 0's
            self._resolves = [(ctx.framebuffer([single]), ctx.framebuffer([multi]))
                              for single, multi in ((self.color, color_ms), (self.depth_ids, depth_ids_ms))]
            self._resources += [color_ms, depth_ids_ms, zbuffer, self.fbo]
            self._resources += [fbo for pair in self._resolves for fbo in pair]
        else:
            zbuffer = ctx.depth_renderbuffer(size)
            self.fbo = ctx.framebuffer([self.color, self.depth_ids], zbuffer)
            self._resources += [zbuffer, self.fbo]

    def _upload(self, mesh: SceneMesh):
        """One indexed mesh, faces sorted by 2 m chunk, equal corners shared as one vertex."""
        textured = [p for p in mesh.parts if p.texture is not None]
        layer_of = {id(p): i for i, p in enumerate(textured)}
        records, chunks, corners_all = [], [], []
        for part in mesh.parts:
            faces = part.faces
            corners = part.vertices[faces]
            data = np.zeros(len(faces) * 3, dtype=[("p", "f4", 3), ("uv", "f4", 2), ("c", "u1", 4),
                                                    ("light", "f4", 3), ("layer", "f4"), ("id", "i4")])
            flat = faces.reshape(-1)
            data["p"] = part.vertices[flat]
            if part.uv is not None:
                data["uv"] = part.uv[flat]
            data["c"] = part.colors[flat] if part.colors is not None else 180
            data["light"] = part.light[flat] if part.light is not None else -1.0   # -1: unlit, flat shading
            data["layer"] = layer_of.get(id(part), -1)
            data["id"] = np.repeat(part.face_ids, 3)
            records.append(data.reshape(-1, 3))
            corners_all.append(corners)
            cell = np.floor(corners.mean(axis=1)[:, :2] / self.chunk_size).astype(np.int64)
            # 0: colour; 1: textured; 2: textured and double-sided (never culled)
            group = np.full((len(faces), 1), 0 if part.texture is None else 2 if part.double_sided else 1)
            chunks.append(np.hstack([group, cell]))
        records, corners = np.concatenate(records), np.concatenate(corners_all)
        keys, chunk = np.unique(_row_keys(np.concatenate(chunks)), return_inverse=True)
        chunk = chunk.ravel()
        groups = np.concatenate([c[:, 0] for c in chunks])
        self.chunk_textured = np.zeros(len(keys), bool)   # chunks sort colour first, then textured
        self.chunk_textured[chunk[groups > 0]] = True
        self.chunk_double_sided = np.zeros(len(keys), bool)
        self.chunk_double_sided[chunk[groups == 2]] = True
        order = np.argsort(chunk, kind="stable")
        chunk, records, corners = chunk[order], records[order].reshape(-1), corners[order]
        unique, first_use, index = _unique_records(records)
        # number vertices in order of first use, so each chunk's draw touches a compact vertex
        # range (llvmpipe shades every vertex between a draw's smallest and largest index)
        order = np.argsort(first_use, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        vbo = self.ctx.buffer(unique[order].view(records.dtype).tobytes())
        ibo = self.ctx.buffer(rank[index].astype("i4").tobytes())
        self.vao = self.ctx.vertex_array(
            self.program,
            [(vbo, "3f 2f 4f1 3f 1f 1i", "in_position", "in_uv", "in_color", "in_light", "in_layer", "in_id")],
            index_buffer=ibo, index_element_size=4)
        self._resources += [vbo, ibo, self.vao]
        self.textures = self._texture_array(textured)
        starts = np.flatnonzero(np.r_[True, chunk[1:] != chunk[:-1]])
        ends = np.r_[starts[1:], len(chunk)]
        self.chunk_boxes = np.stack([
            np.stack([corners[a:b].reshape(-1, 3).min(0), corners[a:b].reshape(-1, 3).max(0)])
            for a, b in zip(starts, ends)])
        self.chunk_ranges = np.stack([starts, ends], axis=1)
        # each chunk box's 8 corners in homogeneous coordinates, for the per-frame culling tests
        lo, hi = self.chunk_boxes[:, 0], self.chunk_boxes[:, 1]
        corners = np.where(_CORNER_SIGNS[None] == 1, hi[:, None, :], lo[:, None, :])
        self.chunk_corners = np.concatenate([corners, np.ones((*corners.shape[:2], 1))], axis=-1)

    def _texture_array(self, textured: list):
        """The textured parts' images as one texture array (a layer each, at one size), or None."""
        if not textured:
            return None
        limit = int(self.ctx.info.get("GL_MAX_ARRAY_TEXTURE_LAYERS", 2048))
        if len(textured) > limit:
            raise RendererError(f"the mesh has {len(textured)} textured parts, but this OpenGL holds at most "
                                f"{limit} texture layers: merge parts that share an image")
        size = texture_size([p.texture.size for p in textured])
        pixels = b"".join(p.texture.convert("RGB").resize((size, size)).tobytes() for p in textured)
        textures = self.ctx.texture_array((size, size, len(textured)), 3, pixels)
        textures.build_mipmaps()
        textures.repeat_x = textures.repeat_y = True
        self._resources.append(textures)
        return textures

    def render(self, camera: Camera) -> dict[str, np.ndarray]:
        """rgb (H, W, 3) uint8, depth (H, W) float32 metres (0: nothing), semantic (H, W) int32 (-1)."""
        if self.closed:
            raise RendererError("renderer is closed")
        if (camera.width, camera.height) != (self.width, self.height):
            raise ConfigError(f"camera is {camera.width}x{camera.height}, renderer {self.width}x{self.height}")
        with self.ctx:
            return self._render(camera)

    def _render(self, camera: Camera) -> dict[str, np.ndarray]:
        import moderngl

        view = camera.view_matrix()
        mvp = camera.projection_matrix() @ view
        self.fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        self.fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)  # depth target 0 and id target 0 = no hit
        self.program["mvp"].write(mvp.T.astype("f4").tobytes())
        if self.textures is not None:
            self.textures.use(0)
            self.program["tex"].value = 0
        clip = self.chunk_corners @ mvp.T                # (chunks, 8, 4) clip coordinates
        pending = _in_frustum(clip)
        gap = np.maximum(self.chunk_boxes[:, 0] - camera.position, camera.position - self.chunk_boxes[:, 1])
        distance = np.linalg.norm(np.maximum(gap, 0.0), axis=1)   # from the camera to each chunk's box
        # nearest first, ring by ring: each ring after the first skips the chunks wholly behind the
        # depth drawn so far (occlusion culling: furniture, walls and rooms behind nearer walls)
        drawn, occluder, read_at = 0, None, 0
        for radius in OCCLUDER_RINGS:
            ring = pending & (distance <= radius)
            pending &= ~ring
            if self.occlusion_culling and drawn and ring.any():
                if read_at != drawn:   # read back only when something was drawn since the last read
                    occluder, read_at = self._read_depth_ids()[..., 0].view(np.float32), drawn
                candidates = np.flatnonzero(ring)
                ring[candidates[_behind(clip[candidates], occluder)]] = False
            drawn += self._draw_ring(ring)
        self.last_drawn = drawn
        shape = (self.height, self.width)
        depth_ids = self._read_depth_ids()[::-1]
        rgb = np.frombuffer(self._read(0, 3, "f1"), np.uint8).reshape(*shape, 3)
        return {"rgb": rgb[::-1].copy(), "depth": depth_ids[..., 0].view(np.float32).copy(),
                "semantic": depth_ids[..., 1].astype(np.int32) - 1}

    def _read(self, attachment: int, components: int, dtype: str) -> bytes:
        """One attachment's pixels (rows bottom up), resolved first where the frame is multisampled."""
        if not self.samples:
            return self.fbo.read(components=components, attachment=attachment, dtype=dtype)
        single, multi = self._resolves[attachment]
        self.ctx.copy_framebuffer(single, multi)
        self.fbo.use()
        return single.read(components=components, dtype=dtype)

    def _read_depth_ids(self) -> np.ndarray:
        """(H, W, 2) uint32, rows bottom up: the linear depth's float bits and the object id + 1."""
        data = np.frombuffer(self._read(1, 2, "u4"), np.uint32)
        return data.reshape(self.height, self.width, 2)

    def _draw_ring(self, chunks: np.ndarray) -> int:
        """Draw the chosen chunks: textured ones (back faces culled but for double-sided parts), then
        colour ones; triangles drawn."""
        import moderngl

        self.program["textured"].value = True
        if self.cull_textured:
            self.ctx.enable(moderngl.CULL_FACE)
        drawn = self._draw(chunks & self.chunk_textured & ~self.chunk_double_sided)
        self.ctx.disable(moderngl.CULL_FACE)
        drawn += self._draw(chunks & self.chunk_double_sided)
        self.program["textured"].value = False
        return drawn + self._draw(chunks & ~self.chunk_textured)

    def _draw(self, chunks: np.ndarray) -> int:
        """Draw the chosen chunks (a boolean mask), merged into contiguous runs; triangles drawn."""
        import moderngl

        drawn = 0
        for first, last in _runs(self.chunk_ranges[chunks]):
            self.vao.render(moderngl.TRIANGLES, vertices=int(last - first) * 3, first=int(first) * 3)
            drawn += int(last - first)
        return drawn

    def close(self):
        if self.closed:
            return
        with self.ctx:
            for resource in reversed(self._resources):
                resource.release()
        self._resources.clear()
        if self._own_ctx:
            self.ctx.release()
        self.closed = True

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _row_keys(rows: np.ndarray) -> np.ndarray:
    """One int64 per row of small non-negative-offset integers, ordered as the rows are
    lexicographically (a 1-D sort instead of ``np.unique(axis=0)``'s byte sort)."""
    rows = rows - rows.min(0)
    sizes = rows.max(0) + 1
    keys = np.zeros(len(rows), np.int64)
    for column, size in zip(rows.T, sizes):
        keys = keys * int(size) + column
    return keys


_HASH_MULTIPLIERS = np.random.default_rng(0).integers(1, 2**63, size=64, dtype=np.uint64) | np.uint64(1)


def _unique_records(records: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct records, where each first occurs, and for each record the index of its own:
    ``np.unique(..., return_index=True, return_inverse=True)`` over whole records, exactly, but
    sorting one 64-bit hash of each instead of their bytes. Records that share a hash are checked
    byte for byte; should two different ones ever collide, the byte sort decides."""
    words = records.view(np.uint8).reshape(len(records), -1)
    if words.shape[1] % 4 == 0 and words.shape[1] // 4 <= len(_HASH_MULTIPLIERS):
        words = words.view(np.uint32)
        with np.errstate(over="ignore"):
            hashes = words.astype(np.uint64) @ _HASH_MULTIPLIERS[:words.shape[1]]
        _, first, index = np.unique(hashes, return_index=True, return_inverse=True)
        index = index.ravel()
        if np.array_equal(words[first][index], words):
            return records[first], first, index
    unique, first, index = np.unique(records.view(np.dtype((np.void, records.dtype.itemsize))),
                                     return_index=True, return_inverse=True)
    return unique.view(records.dtype), first, index.ravel()


def _runs(ranges: np.ndarray):
    """Merge (start, end) face ranges that touch into maximal runs."""
    if len(ranges) == 0:
        return []
    breaks = np.flatnonzero(ranges[1:, 0] != ranges[:-1, 1]) + 1
    starts = np.r_[0, breaks]
    ends = np.r_[breaks, len(ranges)] - 1
    return list(zip(ranges[starts, 0], ranges[ends, 1]))


def _in_frustum(clip: np.ndarray) -> np.ndarray:
    """Which boxes, given as their corners' clip coordinates (K, 8, 4), intersect the clip volume
    (conservative: a box is out only when all its corners are beyond one plane)."""
    outside = np.zeros(len(clip), dtype=bool)
    w = clip[..., 3]
    for axis in range(3):
        outside |= np.all(clip[..., axis] > w, axis=1)
        outside |= np.all(clip[..., axis] < -w, axis=1)
    return ~outside


def _behind(clip: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Which boxes, given as their corners' clip coordinates (K, 8, 4), lie wholly behind the linear
    depth image ``depth`` (H, W; rows bottom up; 0 = nothing drawn): every pixel the box's screen
    rectangle can cover holds a surface nearer than the box's nearest point. Conservative: a box
    reaching behind the camera is never hidden."""
    height, width = depth.shape
    tile = OCCLUSION_TILE
    rows, cols = -(-height // tile), -(-width // tile)
    padded = np.full((rows * tile, cols * tile), np.inf, dtype=np.float32)
    padded[:height, :width] = depth
    padded[padded == 0] = np.inf                     # nothing drawn there: hides nothing
    table = _range_max_table(_tile_max(padded, tile))
    w = clip[..., 3]                                 # distance along the view axis
    in_front = np.all(w > 1e-4, axis=1)
    w_safe = np.where(in_front[:, None], w, 1.0)
    # the pixels whose centres the projected box can cover, one pixel wider on each side, in tiles
    px = (clip[..., 0] / w_safe + 1) * (0.5 * width)
    py = (clip[..., 1] / w_safe + 1) * (0.5 * height)
    x0 = np.clip((px.min(1) - 1) // tile, 0, cols - 1).astype(np.int64)
    x1 = np.clip((px.max(1) + 1) // tile, 0, cols - 1).astype(np.int64)
    y0 = np.clip((py.min(1) - 1) // tile, 0, rows - 1).astype(np.int64)
    y1 = np.clip((py.max(1) + 1) // tile, 0, rows - 1).astype(np.int64)
    x1, y1 = np.maximum(x1, x0), np.maximum(y1, y0)
    farthest_occluder = _range_max(table, y0, y1, x0, x1)
    return in_front & (w.min(axis=1) > farthest_occluder * (1 + OCCLUSION_MARGIN))


def _tile_max(values: np.ndarray, tile: int) -> np.ndarray:
    """Max over each tile x tile block (strided maxima: much faster than reshape + max here)."""
    columns = values[:, 0::tile].copy()
    for offset in range(1, tile):
        np.maximum(columns, values[:, offset::tile], out=columns)
    blocks = columns[0::tile].copy()
    for offset in range(1, tile):
        np.maximum(blocks, columns[offset::tile], out=blocks)
    return blocks


def _range_max_table(values: np.ndarray) -> np.ndarray:
    """table[a, b, y, x] = max of values[y : y + 2**a, x : x + 2**b] (a 2D sparse table)."""
    rows, cols = values.shape
    levels_y, levels_x = rows.bit_length(), cols.bit_length()
    table = np.empty((levels_y, levels_x, rows, cols), dtype=values.dtype)
    table[0, 0] = values
    for b in range(1, levels_x):
        step = 1 << (b - 1)
        table[0, b] = table[0, b - 1]
        np.maximum(table[0, b - 1, :, :-step], table[0, b - 1, :, step:], out=table[0, b, :, :-step])
    for a in range(1, levels_y):
        step = 1 << (a - 1)
        table[a] = table[a - 1]
        np.maximum(table[a - 1, :, :-step], table[a - 1, :, step:], out=table[a, :, :-step])
    return table


def _range_max(table: np.ndarray, y0, y1, x0, x1) -> np.ndarray:
    """Max over the inclusive tile ranges [y0, y1] x [x0, x1], one per box, from four lookups."""
    a = np.log2(y1 - y0 + 1).astype(np.int64)
    b = np.log2(x1 - x0 + 1).astype(np.int64)
    ya, xb = y1 - (1 << a) + 1, x1 - (1 << b) + 1
    return np.maximum(np.maximum(table[a, b, y0, x0], table[a, b, ya, x0]),
                      np.maximum(table[a, b, y0, xb], table[a, b, ya, xb]))
