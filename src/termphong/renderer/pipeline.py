"""From a Scene to a float32 linear frame: place, rasterize, shade, occlude.

`render` is an edge: it resolves the shader name and the scene's occlusion method once; below it
only `ShadingModel` and `occlusion.Occlusion` objects travel. Occlusion scales the ambient term
alone (`ambient_term`): the frame is linear and that term is fixed by the lighting equations, so
subtracting (1 - AO) * ambient is exact for every shading model, plugins included.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from functools import partial

import numpy as np

from termphong import mesh as meshes  # the package: `mesh` names a Mesh here
from termphong.mesh import lod, textures
from termphong.occlusion import Occlusion, OcclusionInput, get_method, occlude
from termphong.renderer import kernels, raster, surfaces, terms
from termphong.renderer.culling import cull_back_faces
from termphong.renderer.frame import DrawItem, FrameSetup, Packed, Surface
from termphong.renderer.tessellation import auto_segments, lod_level
from termphong.scene import Scene, SceneObject, camera
from termphong.shading import ShadingModel, expect_model
from termphong.shading.registry import get_shader
from termphong.util import threads
from termphong.util.limits import MAX_FRAME_SIDE

LAMP_SPIN = 55.0  # degrees per second about z, as the original demo's lamp cube
TOP_LEFT_RULE = True  # the fill-rule orientation that matches llvmpipe (see tests)


def file_triangles(scene: Scene) -> int:
    """Triangles in the scene's mesh files at their full detail (the status bar's "in the
    file"); 0 for a scene of procedural meshes only."""
    return sum(meshes.load_file(obj.mesh_path, obj.smooth).triangles
               for obj in scene.objects if obj.is_mesh_file and obj.mesh_path is not None)


def animated(scene: Scene) -> bool:
    """Whether the frame changes with scene time: something spins (lamp cubes always do)."""
    return (any(obj.spin != 0.0 for obj in scene.objects)
            or any(light.lamp > 0.0 for light in scene.lights))


def object_mesh(scene: Scene, obj: SceneObject, width: int, height: int,
                model: ShadingModel, pixel_aspect: float = 1.0,
                lod_wait: bool = True, playing: bool = False,
                motion: bool = False) -> meshes.Mesh:
    """`obj`'s mesh; an auto-tessellated sphere is as fine as `model` needs at this size, a
    mesh file's level of detail as fine as this size and zoom can show (`playing`: scene time
    runs, a spinning object may be drawn coarser; `motion`: so may any, while the view moves;
    tessellation.lod_level). With
    `lod_wait=False` a detail chain still being built is not waited for: the file's own mesh
    is drawn."""
    shape = meshes.SHAPES.get(obj.mesh)
    if shape is not None:
        seg = obj.segments
        if shape.segmented and isinstance(seg, str):
            seg = auto_segments(scene, obj, width, height, model)
        return shape.mesh(seg)
    if obj.lod == "full":
        return meshes.load_file(obj.mesh_path, obj.smooth)
    chain = lod.chain(obj.mesh_path, obj.smooth, wait=lod_wait)
    if chain is None:
        return meshes.load_file(obj.mesh_path, obj.smooth)
    return lod_level(scene, obj, chain, width, height, model, pixel_aspect, playing, motion)


def coarser_in_motion(scene: Scene, width: int, height: int, model: ShadingModel,
                      pixel_aspect: float = 1.0) -> bool:
    """Whether the motion rule draws some mesh file of `scene` coarser than the still rule at
    this size: only then does a view that stops moving owe an exact frame."""
    for obj in scene.objects:
        if obj.mesh in meshes.SHAPES or obj.lod != "auto":
            continue
        chain = lod.chain(obj.mesh_path, obj.smooth, wait=False)
        if chain is None or len(chain.levels) == 1:
            continue
        level = partial(lod_level, scene, obj, chain, width, height, model, pixel_aspect)
        if level(motion=True) is not level(motion=False):
            return True
    return False


_parts: dict[int, tuple[meshes.Mesh, list]] = {}
_scratch = threading.local()  # per thread: buffers and arrays kept from frame to frame


def by_material(mesh: meshes.Mesh) -> list[tuple[meshes.Mesh, meshes.FileMaterial | None]]:
    """`mesh` split into one mesh per file material (the kernels take one material per draw
    item), each with only its own vertices; made once per mesh (a chain's levels are few)."""
    key = id(mesh)
    if key in _parts and _parts[key][0] is mesh:
        return _parts[key][1]
    parts = []
    for index, material in enumerate(mesh.materials):
        faces = mesh.faces[mesh.face_material == index]
        if len(faces) == 0:
            continue
        used, local = np.unique(faces, return_inverse=True)
        parts.append((meshes.make(mesh.positions[used], mesh.normals[used],
                                  local.reshape(-1, 3),
                                  uvs=None if mesh.uvs is None else mesh.uvs[used],
                                  colors=None if mesh.colors is None else mesh.colors[used]),
                      material))
    if len(_parts) > 64:
        _parts.clear()
    _parts[key] = (mesh, parts)
    return parts


class _FrameMemo:
    """Arrays made for one frame, kept for the next on the same thread while what they were
    made from is the same: a still object's world-space vertices, its face normals. Meshes are
    read-only, so the inputs' identities (held here, so no id is reused) and the model matrix
    say it. Only what the last two frames used is kept: a view moving its camera round a still
    scene (its commonest frame) places and packs nothing again, and nothing piles up. A
    frame is what turns the memo over (`next_frame`): `prepare` for the placements, each
    `pack` for the packed geometry (a caller may pack items it made itself, with no
    `prepare`), so each memo holds at most two frames' worth."""

    def __init__(self) -> None:
        self.now: dict[tuple, tuple[tuple, object]] = {}
        self.last: dict[tuple, tuple[tuple, object]] = {}

    def next_frame(self) -> None:
        self.last, self.now = self.now, {}

    def get(self, key: tuple, inputs: tuple, make: Callable[[], object]):
        hit = self.now.get(key) or self.last.get(key)
        if hit is None or any(a is not b for a, b in zip(hit[0], inputs, strict=True)):
            hit = (inputs, make())
        self.now[key] = hit
        return hit[1]


def _memo(name: str) -> _FrameMemo:
    """This thread's memo of `name` ("place" or "pack")."""
    memos = getattr(_scratch, "memos", None)
    if memos is None:
        memos = _scratch.memos = {}
    if name not in memos:
        memos[name] = _FrameMemo()
    return memos[name]


def _place(mesh: meshes.Mesh, model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Object space to world space: positions by `model`, normals by its inverse transpose
    (unit again); kept from the last frame while mesh and matrix are the same (_FrameMemo)."""
    model = np.ascontiguousarray(model, dtype=np.float64)
    return _memo("place").get((id(mesh), model.tobytes()), (mesh,),
                       lambda: _placed(mesh, model))


def _placed(mesh: meshes.Mesh, model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_place` done, in numba pieces on the pool: numpy's matmul and norm ran on one thread
    while the others waited."""
    nv = len(mesh.positions)
    positions, normals = np.empty((nv, 3)), np.empty((nv, 3))
    normal = np.ascontiguousarray(camera.normal_matrix(model))
    n = threads.count()
    parts = threads.pieces(nv, threads.MIN_SETUP, n)

    def world_piece(i: int) -> None:
        raster.place(mesh.positions, mesh.normals, model, normal, positions, normals,
                     *threads.bounds(nv, parts, i))

    threads.run(world_piece, parts, n)
    return positions, normals


def camera_matrices(scene: Scene, width: int, height: int,
                    pixel_aspect: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """View and projection; `pixel_aspect` is a pixel's width / height on screen (terminal
    half-blocks are not always square)."""
    cam = scene.camera
    view = camera.view_matrix(cam.position, cam.target, camera.safe_up(cam.position, cam.target,
                                                                        cam.up))
    aspect = width * pixel_aspect / max(height, 1)
    proj = camera.projection_matrix(cam.fov, aspect, cam.near, cam.far)
    return view, proj


def object_model(obj: SceneObject, time: float) -> np.ndarray:
    """The object's model matrix at scene time `time` (it spins about its axis)."""
    return camera.model_matrix(obj.position, obj.scale, obj.axis, obj.angle + obj.spin * time)


def lamps(scene: Scene, time: float) -> list[tuple[np.ndarray, tuple[float, float, float]]]:
    """(model matrix, unlit colour) of the unit cube drawn at each light with lamp > 0."""
    out = []
    for light in scene.lights:
        if light.lamp > 0.0:
            model = camera.model_matrix(light.position, (light.lamp,) * 3, (0.0, 0.0, 1.0),
                                        LAMP_SPIN * time)
            out.append((model, tuple(float(min(max(c, 0.0), 1.0)) for c in light.diffuse)))
    return out


def prepare(scene: Scene, width: int, height: int, model: ShadingModel, time: float = 0.0,
            pixel_aspect: float = 1.0, lod_wait: bool = True,
            playing: bool = False, motion: bool = False) -> FrameSetup:
    """Every object (and lamp) of `scene` at scene time `time`, in world space; spheres with
    `segments = "auto"` are tessellated for this view size and the `model` that draws them,
    mesh files drawn at the level of detail this size can show (object_mesh)."""
    expect_model(model)
    _memo("place").next_frame()
    items = []
    for obj in scene.objects:
        mesh = object_mesh(scene, obj, width, height, model, pixel_aspect, lod_wait, playing,
                           motion)
        placed = object_model(obj, time)
        if obj.material.kind == "file" and mesh.face_material is not None:
            for part, material in by_material(mesh):
                p, n = _place(part, placed)
                array = scene.material_array(obj) if material is None \
                    else obj.material.edited(material).as_array()  # the scene's edits
                label = obj.name if material is None else f"{obj.name}: {material.name}"
                texture = None
                if material is not None and material.texture_path and part.uvs is not None:
                    texture = textures.load(material.texture_path, material.texture)
                items.append(DrawItem(p, n, part.faces, array, None, label,
                                      part.uvs if texture is not None else None, part.colors,
                                      texture))
            continue
        colors = mesh.colors if obj.material.kind == "file" else None  # a PLY's, unless overridden
        p, n = _place(mesh, placed)
        items.append(DrawItem(p, n, mesh.faces, scene.material_array(obj), None, obj.name,
                              colors=colors))
    for i, (model, colour) in enumerate(lamps(scene, time)):
        p, n = _place(meshes.cube(), model)
        items.append(DrawItem(p, n, meshes.cube().faces, np.zeros(10), colour, f"lamp {i}"))
    view, proj = camera_matrices(scene, width, height, pixel_aspect)
    return FrameSetup(items, view, proj, np.asarray(scene.camera.position, dtype=np.float64),
                      scene.lights_array(), np.asarray(scene.background, dtype=np.float64),
                      width, height)


def _surface(items: list[DrawItem], materials: np.ndarray, unlit: np.ndarray) -> Surface:
    uvs = np.concatenate([i.uvs if i.uvs is not None and i.texture is not None
                          else np.zeros((len(i.positions), 2)) for i in items])
    colors = np.concatenate([i.colors if i.colors is not None
                             else np.ones((len(i.positions), 3)) for i in items])
    found: list[textures.Texture] = []
    obj_texture = np.full(len(items), -1, np.int32)
    for j, i in enumerate(items):
        if i.texture is not None and i.uvs is not None:
            if not any(t is i.texture for t in found):
                found.append(i.texture)
            obj_texture[j] = next(k for k, t in enumerate(found) if t is i.texture)
    lit, spec = materials.copy(), materials.copy()
    lit[:, 6:9] = 0.0
    spec[:, 0:6] = 0.0
    spec_unlit = unlit.copy()
    spec_unlit[:, 1:] = 0.0
    return Surface(np.ascontiguousarray(uvs, np.float64), np.ascontiguousarray(colors, np.float64),
                   obj_texture, textures.atlas(found), lit, spec, spec_unlit)


def pack(items: list[DrawItem]) -> Packed:
    k = len(items)
    if k == 0:
        z3 = np.zeros((0, 3))
        return Packed(z3, z3, np.zeros((0, 3), np.int32), np.zeros(0, np.int32),
                      np.zeros(0, np.int32), z3, np.zeros((1, 10)), np.zeros((1, 4)))
    arrays = tuple(a for i in items for a in (i.positions, i.normals, i.faces))
    memo = _memo("pack")
    memo.next_frame()
    geometry = memo.get(tuple(map(id, arrays)), arrays, lambda: _geometry(items))
    materials = np.stack([i.material for i in items]).astype(np.float64)
    unlit = np.zeros((k, 4))
    for j, i in enumerate(items):
        if i.unlit is not None:
            unlit[j] = (1.0, *i.unlit)
    surface = None
    if any(i.texture is not None or i.colors is not None for i in items):
        surface = _surface(items, materials, unlit)
    return Packed(*geometry, materials, unlit, surface)


def _geometry(items: list[DrawItem]) -> tuple[np.ndarray, ...]:
    """The items' vertices and faces end to end: (positions, normals, faces, face_obj,
    vertex_obj, face_normals); kept from the last frame while the items' arrays are the same
    (_FrameMemo: the items of still objects are)."""
    k = len(items)
    offsets = np.cumsum([0] + [len(i.positions) for i in items])
    positions = _join([i.positions for i in items])
    normals = _join([i.normals for i in items])
    if k == 1:  # one copy (the mesh's own faces are read-only), not an offset one and a cast
        faces = np.array(items[0].faces, dtype=np.int32)
    else:
        faces = np.concatenate([i.faces + offsets[j] for j, i in enumerate(items)]).astype(
            np.int32)
    face_obj = np.repeat(np.arange(k, dtype=np.int32), [len(i.faces) for i in items])
    vertex_obj = np.repeat(np.arange(k, dtype=np.int32), [len(i.positions) for i in items])
    return (positions, normals, faces, face_obj, vertex_obj,
            face_normals(positions, normals, faces))


def _join(arrays: list[np.ndarray]) -> np.ndarray:
    """The arrays end to end; a lone one as it is when the kernels can take it as it is (a
    placed item's own arrays, which a large mesh would otherwise copy every frame)."""
    a = arrays[0]
    if len(arrays) == 1 and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.concatenate(arrays)


def face_normals(positions: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Geometric normals, flipped to agree with the triangle's vertex normals."""
    out = np.empty((len(faces), 3))
    n = threads.count()
    parts = threads.pieces(len(faces), threads.MIN_SETUP, n)

    def normals_piece(i: int) -> None:  # one signature for any count: none to load mid-view
        raster.face_normals(positions, normals, faces, out, *threads.bounds(len(faces), parts, i))

    threads.run(normals_piece, parts, n)
    return out


def _records(capacity: int, faces: int) -> tuple[np.ndarray, ...]:
    """Triangle records and per-face (first, count), kept per calling thread from frame to
    frame: fresh pages cost more to touch than setting up the triangles written into them."""
    have = getattr(_scratch, "records", None)
    if have is None or len(have[0]) < capacity or len(have[4]) < faces:
        recs = raster.new_records(max(capacity, len(have[0]) if have else 0))
        counts = max(faces, len(have[4]) if have else 0)
        have = _scratch.records = (*recs, np.empty(counts, np.int64), np.empty(counts, np.int64))
    return have[0], have[1], have[2], have[3], have[4][:faces], have[5][:faces]


def _visibility(width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """This thread's visibility buffers, kept from its last frame of the same size: a fresh
    1920x1080 set is 57 MB the kernel maps, zeroes and the caller unmaps again every frame."""
    have = getattr(_scratch, "visibility", None)
    if have is None or have[0].shape != (height, width):
        have = _scratch.visibility = raster.empty_buffers(width, height)
    return have


Rows = Callable[[int, int, np.ndarray, np.ndarray], None]  # (y0, y1, tri_id, bary)


def rasterize(setup: FrameSetup, packed: Packed, scratch: bool = False, then: Rows | None = None):
    """Visibility buffer (depth, triangle id, barycentrics) for the packed triangles; with
    `scratch`, drawn into buffers the calling thread's next `scratch` frame overwrites, and
    barycentrics defined only where a triangle id is (>= 0; elsewhere left as they were).
    `then(y0, y1, tri_id, bary)`, if given, is called for every band of rows once it is
    filled, on the thread that filled it (kernels.Shading.rows: a frame's fill and shading
    are one pass of the thread pool, and each band is shaded while it is in cache).

    Triangles are set up (a small mesh's in one call, `raster.binned`; a large one's in
    parallel pieces), binned into row bands in submission order, and each band is filled by
    one thread: every pixel sees its triangles in the same order on any number of threads,
    so the frame is bit-identical for every count."""
    w, h = setup.width, setup.height
    if max(w, h) > MAX_FRAME_SIDE:
        raise ValueError(f"a frame side may be at most {MAX_FRAME_SIDE} pixels, not {max(w, h)}")
    n = threads.count()
    depth, tri_id, bary = _visibility(w, h) if scratch else raster.empty_buffers(w, h)
    faces = packed.faces
    nf = faces.shape[0]
    nv = len(packed.positions)
    mvp = setup.proj @ setup.view
    bands = threads.bands(w, h, n)
    parts = threads.pieces(nv, threads.MIN_SETUP, n)
    # A frame cut into bands has the pool at work anyway: a large mesh's set-up is shared out
    # in smaller pieces (on many cores a serial set-up would soon cost more than a band).
    chunks = threads.pieces(nf, threads.MIN_SETUP if bands == 1 else threads.MIN_BANDED_SETUP, n)
    if parts == chunks == bands == 1:  # nothing to share out: one call does it all
        raster.rasterize(packed.positions, mvp, faces, w, h, TOP_LEFT_RULE, depth, tri_id, bary,
                         *_records(nf, nf), not scratch)
        if then is not None:
            then(0, h, tri_id, bary)
        return depth, tri_id, bary
    if max(nf, nv) < threads.MIN_SETUP:  # one call: waking the pool would cost more
        rec_i, rec_f, rec_g, rec_face, cuts, starts, items = raster.binned(
            packed.positions, mvp, faces, w, h, TOP_LEFT_RULE, bands, *_records(nf, nf))
    else:
        rec_i, rec_f, rec_g, rec_face, cuts, starts, items = _set_up(
            packed, mvp, w, h, bands, parts, chunks, n)

    def fill_piece(b: int) -> None:
        y0, y1 = cuts[b], cuts[b + 1]
        raster.fill_band(items[starts[b]:starts[b + 1]], y0, depth[y0:y1], tri_id[y0:y1],
                         bary[y0:y1], rec_i, rec_f, rec_g, rec_face, not scratch)
        if then is not None:
            then(y0, y1, tri_id, bary)

    threads.run(fill_piece, len(cuts) - 1, n)
    return depth, tri_id, bary


def _set_up(packed: Packed, mvp: np.ndarray, w: int, h: int, bands: int, parts: int,
            chunks: int, n: int) -> tuple[np.ndarray, ...]:
    """`raster.binned` for a large mesh, its vertices and faces in pieces on the pool: the
    records, the bands' row bounds and the records per band."""
    faces = packed.faces
    nf, nv = faces.shape[0], len(packed.positions)
    clip = np.empty((nv, 4))
    codes = np.empty(nv, np.int32)
    xy = np.empty((nv, 2), np.int64)
    zq = np.empty((nv, 2))

    def clip_piece(i: int) -> None:  # in numba, not numpy: BLAS threads spin on a busy core
        v0, v1 = threads.bounds(nv, parts, i)
        raster.to_clip(packed.positions, mvp, v0, v1, clip, codes)
        raster.project_vertices(clip, codes, v0, v1, w, h, xy, zq)

    threads.run(clip_piece, parts, n)
    crossing = raster.crossing_faces(codes, faces)
    rec_i, rec_f, rec_g, rec_face, first, count = _records(nf + raster.MAX_FANS * len(crossing),
                                                           nf)

    def setup_piece(i: int) -> None:
        f0, f1 = threads.bounds(nf, chunks, i)
        raster.setup_faces(xy, zq, codes, faces, f0, f1, w, h, TOP_LEFT_RULE, rec_i, rec_f,
                           rec_g, rec_face, first, count)

    threads.run(setup_piece, chunks, n)
    if len(crossing):
        raster.setup_clipped(clip, faces, crossing, nf, w, h, TOP_LEFT_RULE, rec_i, rec_f,
                             rec_g, rec_face, first, count)
    # Bands of about equal fill work (not equal height), binned in submission order. Their
    # shading (`then`) follows the fill's work: weighing it more balanced the torus no better.
    cuts = threads.balanced(raster.row_work(first, count, rec_i, w, h), bands)
    starts, items = _bin(first, count, rec_i, cuts, threads.pieces(nf, threads.MIN_SETUP, n), n)
    return rec_i, rec_f, rec_g, rec_face, cuts, starts, items


def _bin(first, count, rec_i, cuts, pieces: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The records per band (bounds `cuts`), in submission order: (starts, items), band b's at
    items[starts[b]:starts[b + 1]]. A large mesh is binned by pieces of its faces in parallel:
    piece i's records go to run (band, i) of `items`, so each band keeps submission order."""
    nf = len(first)
    if pieces == 1:
        return raster.bin_rows(first, count, rec_i, cuts)
    bands = len(cuts) - 1
    band = raster.band_of_rows(cuts)
    runs = np.empty((pieces, bands), np.int64)

    def count_piece(i: int) -> None:
        raster.bin_count(first, count, rec_i, *threads.bounds(nf, pieces, i), band, runs[i])

    threads.run(count_piece, pieces, n)
    offsets = np.concatenate(([0], np.cumsum(runs.T)))  # band-major: band b's runs in order
    fill = offsets[:-1].reshape(bands, pieces).T.copy()  # where piece i writes into band b
    items = np.empty(offsets[-1], np.int64)

    def place_piece(i: int) -> None:
        raster.bin_place(first, count, rec_i, *threads.bounds(nf, pieces, i), band, fill[i],
                         items)

    threads.run(place_piece, pieces, n)
    return offsets[::pieces], items


def shade(setup: FrameSetup, packed: Packed, tri_id, bary, model: ShadingModel,
          albedo: np.ndarray | None = None) -> np.ndarray:
    """Colour the visibility buffer with `model`'s shading pass (at the stage it asks for).
    A float32 (height, width, 3) `albedo` is filled with each pixel's albedo: texture x vertex
    colour, ones where there is neither (what ambient occlusion scales the ambient term by)."""
    return kernels.pass_for(model).shade(setup, packed, tri_id, bary, albedo)


def ambient_term(setup: FrameSetup, packed: Packed, tri_id: np.ndarray,
                 albedo: np.ndarray | None = None) -> np.ndarray:
    """The ambient term of the lighting equations per pixel, float32 (h, w, 3): the sum over
    lights of La * ka with the pixel's material (docs/lighting.md), times the pixel's albedo
    (texture x vertex colour, from `shade`) where given; zero on the background and lamp
    cubes. The one place it is computed: ambient occlusion scales exactly this."""
    lights = np.asarray(setup.lights, dtype=np.float64).reshape(-1, 12)
    per_object = packed.materials[:, 0:3] * lights[:, 3:6].sum(axis=0)  # (k, 3)
    per_object[packed.unlit[:, 0] > 0.0] = 0.0
    per_face = np.concatenate([per_object[packed.face_obj], np.zeros((1, 3))])  # -1: nothing
    term = per_face.astype(np.float32).take(tri_id, axis=0, mode="wrap")  # -1: the last row
    if albedo is not None:
        term *= albedo
    return term


def occlusion_input(setup: FrameSetup, packed: Packed, depth: np.ndarray, tri_id: np.ndarray,
                    bary: np.ndarray) -> OcclusionInput:
    """What an occlusion method sees of a frame (occlusion.OcclusionInput)."""
    covered, position, normal = surfaces.surfaces(
        tri_id, bary, packed.positions, packed.normals, packed.faces, packed.face_obj,
        packed.face_normals, packed.unlit)
    lit = packed.unlit[:, 0] <= 0.0  # per object: lamp cubes do not occlude
    return OcclusionInput(setup.width, setup.height, covered, position, normal, depth,
                          setup.view, setup.proj, setup.eye, packed.positions, packed.faces,
                          lit[packed.face_obj], lit[packed.vertex_obj])


Progress = Callable[[int, int], None]  # (samples done, samples goal) per pixel


def converge(frame: OcclusionInput, ao: Occlusion, progress: Progress | None = None
             ) -> np.ndarray:
    """The AO term, refined until a converging method reports its goal met (one call of any
    other method); `progress` hears of every step."""
    term = occlude(frame, ao)
    while ao.method.converges:
        done, goal = ao.samples_done, ao.samples_goal
        if progress is not None and done is not None and goal is not None:
            progress(done, goal)
        if done is None or goal is None or done >= goal:
            break
        term = occlude(frame, ao)
    return term


def render_setup(setup: FrameSetup, model: ShadingModel, ao: Occlusion | None = None,
                 converged: bool = False, progress: Progress | None = None,
                 albedo: np.ndarray | None = None) -> np.ndarray:
    """The shaded frame; with `ao`, its ambient term occluded (refined to the method's goal
    when `converged`). `ao.term` keeps the AO term of this frame; `albedo`, if given, gets
    each pixel's albedo (see `shade`)."""
    packed = pack(setup.items)
    if ao is not None and albedo is None and packed.surface is not None:
        albedo = np.empty((setup.height, setup.width, 3), np.float32)  # a plain frame's is 1
    shading = kernels.pass_for(model).begin(setup, packed, albedo)
    with shading.timed():  # each band shaded right after it is filled; buffers dropped after
        depth, tri_id, bary = rasterize(setup, packed, scratch=True, then=shading.rows)
    frame = shading.out
    if ao is None:
        return frame
    term = _occlude(setup, packed, depth, tri_id, bary, ao, converged, progress)
    taken = ambient_term(setup, packed, tri_id, albedo)
    taken *= (1.0 - term)[..., None]  # in place: a frame-sized temporary costs page faults
    frame -= taken
    return frame


def scene_occlusion(scene: Scene) -> Occlusion | None:
    """The scene's ambient occlusion, its method resolved (None when "off"), with fresh state.
    Keep it and pass it to every frame of one view: a converging method accumulates in it."""
    method = get_method(scene.ambient_occlusion.method)
    return None if method is None else Occlusion(method, scene.ambient_occlusion)


def _model(scene: Scene, shader: str | ShadingModel | None) -> ShadingModel:
    return shader if isinstance(shader, ShadingModel) else get_shader(shader or scene.shader)


def render(scene: Scene, width: int, height: int, shader: str | ShadingModel | None = None,
           time: float = 0.0, occlusion: Occlusion | None = None, converged: bool = False,
           progress: Progress | None = None, term: str | None = None,
           light: int | None = None, cull: bool = False) -> np.ndarray:
    """The frame as float32 (height, width, 3), linear and unclamped; `shader` is a name or a
    ShadingModel, by default the scene's own. The scene's ambient occlusion applies (none with
    method "off"): `occlusion` (scene_occlusion) carries a view's state across calls, else each
    call starts afresh; `converged` refines a converging method to its goal. `term` and
    `light` draw one term of the equation, of one light (renderer/terms.py); `cull` drops the
    back faces (renderer/culling.py)."""
    if width < 1 or height < 1:
        raise ValueError(f"frame size must be at least 1x1, not {width}x{height}")
    model = _model(scene, shader)
    terms.check(term, light, len(scene.lights))
    ao = occlusion if occlusion is not None else scene_occlusion(scene)
    setup = prepare(scene, width, height, model, time)
    if cull:
        setup = cull_back_faces(setup)
    if term is not None or light is not None:
        setup = terms.only(setup, term, light)
    return render_setup(setup, model, ao, converged, progress)


def occlusion_term(scene: Scene, width: int, height: int,
                   shader: str | ShadingModel | None = None, time: float = 0.0,
                   occlusion: Occlusion | None = None, converged: bool = False,
                   progress: Progress | None = None) -> np.ndarray:
    """The AO term alone, float32 (height, width) in [0, 1] (1: open, and wherever no lit
    surface shows); all ones when the scene's method is "off"."""
    if width < 1 or height < 1:
        raise ValueError(f"frame size must be at least 1x1, not {width}x{height}")
    ao = occlusion if occlusion is not None else scene_occlusion(scene)
    if ao is None:
        return np.ones((height, width), dtype=np.float32)
    setup = prepare(scene, width, height, _model(scene, shader), time)  # tessellated for it
    return occlusion_setup(setup, ao, converged, progress)


def occlusion_setup(setup: FrameSetup, ao: Occlusion, converged: bool = False,
                    progress: Progress | None = None) -> np.ndarray:
    """The AO term alone of a prepared frame (what `occlusion_term` returns; the viewer
    prepares its own frames, at its pixel aspect), kept in `ao.term` too."""
    packed = pack(setup.items)
    depth, tri_id, bary = rasterize(setup, packed)
    return _occlude(setup, packed, depth, tri_id, bary, ao, converged, progress)


def _occlude(setup: FrameSetup, packed: Packed, depth: np.ndarray, tri_id: np.ndarray,
             bary: np.ndarray, ao: Occlusion, converged: bool,
             progress: Progress | None) -> np.ndarray:
    """The AO term of a rasterized frame: one call of the method, or refined to its goal."""
    frame = occlusion_input(setup, packed, depth, tri_id, bary)
    return converge(frame, ao, progress) if converged else occlude(frame, ao)
