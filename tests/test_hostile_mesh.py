"""Issue 22, the second hostile probe: mesh files and what they reference. Names from a file
reach stderr escaped; NaN is refused by file and key; a FIFO is never opened; a texture that
cannot be decoded is a warning (glTF as OBJ), decoded once and within a total; the content
store's arrays are checked before a kernel indexes them."""

from __future__ import annotations

import base64
import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

import termphong
from termphong.mesh import MeshError, load_file, lod, textures
from termphong.mesh import load as mesh_load
from termphong.mesh import store as mesh_store
from termphong.tui.color_editor import ColorEditor, to_hex

OSC52 = "\x1b]52;c;SGVsbG8=\x07"
TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"


def run(*args: str, timeout=300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "termphong", *args], capture_output=True,
                          timeout=timeout, **kw)


def stderr_of(proc: subprocess.CompletedProcess) -> str:
    """stderr, checked: no traceback, no Python warning, no control byte but newlines."""
    err = proc.stderr.decode("utf-8", "replace")
    assert "Traceback" not in err and "Warning" not in err and "site-packages" not in err, err
    assert not any(b < 0x20 and b != 0x0a or b == 0x7f for b in proc.stderr), err
    return err


def obj_with(folder: Path, mtl: str, name: str = "m") -> Path:
    """A textured triangle whose material `name` is the MTL text `mtl`."""
    (folder / f"{name}.mtl").write_text(f"newmtl {name}\n{mtl}\n", encoding="utf-8")
    path = folder / f"{name}.obj"
    path.write_text(f"mtllib {name}.mtl\nusemtl {name}\n{TRIANGLE}", encoding="utf-8")
    return path


def gltf_with(folder: Path, materials: list[dict], images: list[str] = (),
              nodes: list[dict] | None = None, name: str = "g.gltf") -> Path:
    """A textured triangle per material, each its own node, as a .gltf with embedded data."""
    buf = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<6f", 0, 0, 1, 0, 0, 1) \
        + struct.pack("<3H", 0, 1, 2) + b"\0\0"
    count = len(materials)
    tree = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(count))}],
        "nodes": nodes if nodes is not None else [{"mesh": i} for i in range(count)],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                    "indices": 2, "material": i}]} for i in range(count)],
        "materials": materials,
        "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(buf).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                        {"buffer": 0, "byteOffset": 36, "byteLength": 24},
                        {"buffer": 0, "byteOffset": 60, "byteLength": 6}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
                      {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}],
    }
    if images:
        tree["images"] = [{"uri": u} for u in images]
        tree["textures"] = [{"source": i} for i in range(len(images))]
    path = folder / name
    path.write_text(json.dumps(tree))  # json writes NaN and Infinity as glTF files may
    return path


def material(name="m", texture=None, **pbr) -> dict:
    table = {"baseColorFactor": [1, 1, 1, 1], **pbr}
    if texture is not None:
        table["baseColorTexture"] = {"index": texture}
    return {"name": name, "pbrMetallicRoughness": table}


def render(path: Path, tmp_path: Path, **kw) -> subprocess.CompletedProcess:
    return run("render", str(path), "-o", str(tmp_path / "out.png"), "--size", "32x24", **kw)


# --- 1: names from files are escaped in warnings -----------------------------------------


@pytest.mark.parametrize("kind", ["obj", "gltf"])
def test_names_from_a_mesh_file_reach_stderr_escaped(tmp_path, kind):
    if kind == "obj":
        path = obj_with(tmp_path, f"Kd 1 0 0\nd 0.5\nmap_Kd {OSC52}.png", name="m")
    else:
        path = gltf_with(tmp_path, [material(f"{OSC52}name", 0, baseColorFactor=[1, 1, 1, .5])],
                         [f"{OSC52}.png"])
    proc = render(path, tmp_path)
    err = stderr_of(proc)
    assert proc.returncode == 0, err
    assert "\\x1b]52;c;SGVsbG8=\\x07.png" in err and "not found" in err
    assert "transparency" in err and "\x1b" not in err


# --- 2, 12, 13: NaN and infinities -------------------------------------------------------


@pytest.mark.parametrize("line, key", [("Kd nan 0 0", "Kd nan 0 0"), ("Ns nan", "Ns nan"),
                                       ("Ka 0 NaN 0", "Ka 0 NaN 0"), ("d -nan", "d -nan")])
def test_nan_in_an_mtl_is_refused_naming_file_material_and_key(tmp_path, line, key):
    path = obj_with(tmp_path, f"Kd 1 0 0\n{line}", name="m")
    proc = render(path, tmp_path)
    err = stderr_of(proc)
    assert proc.returncode == 2 and len(err.strip().splitlines()) == 1, err
    assert f"{path}: m.mtl: material m: {key}: NaN where a number belongs" in err
    assert "shading plugin" not in err and not (tmp_path / "out.png").exists()


def test_the_colour_swatch_never_sees_nan():
    assert to_hex((float("nan"), 0.5, 2.0)) == "#0080ff"
    assert ColorEditor((float("nan"), float("nan"), 0.25)).rgb == (0.0, 0.0, 0.25)


def test_gltf_factors_beyond_range_are_clamped_and_nan_named(tmp_path):
    big = gltf_with(tmp_path, [material(metallicFactor=float("inf"))], name="big.gltf")
    big.write_text(big.read_text().replace("Infinity", "1e400"))  # valid JSON, inf in Python
    proc = render(big, tmp_path)
    assert proc.returncode == 0 and stderr_of(proc) == ""
    (m,) = load_file(big).materials
    assert m.diffuse == (0.0, 0.0, 0.0) and m.specular == (1.0, 1.0, 1.0)  # metallic 1
    nan = gltf_with(tmp_path, [material(roughnessFactor=float("nan"))], name="nan.gltf")
    with pytest.raises(MeshError, match=r"materials\[0\]\.pbrMetallicRoughness\."
                                        r"roughnessFactor: NaN"):
        load_file(nan)


@pytest.mark.parametrize("key", ["matrix", "translation", "rotation"])
def test_a_nan_node_transform_is_named_without_numpy_warnings(tmp_path, key):
    size = {"matrix": 16, "translation": 3, "rotation": 4}[key]
    path = gltf_with(tmp_path, [material()], nodes=[{"mesh": 0, key: [float("nan")] * size}])
    proc = render(path, tmp_path)
    err = stderr_of(proc)
    assert proc.returncode == 2 and err.strip() == \
        f"termphong: {path}: nodes[0].{key}: NaN, infinite or not a number", err


# --- 3: a FIFO is never opened -----------------------------------------------------------


@pytest.mark.parametrize("what", ["map_Kd", "mtllib", "map_Kd link"])
def test_an_obj_naming_a_fifo_is_refused_without_opening_it(tmp_path, what):
    os.mkfifo(tmp_path / "fifo")
    if what == "mtllib":
        path = tmp_path / "x.obj"
        path.write_text(f"mtllib fifo\n{TRIANGLE}")
    else:
        target = "fifo"
        if what == "map_Kd link":
            (tmp_path / "tex.png").symlink_to("fifo")
            target = "tex.png"
        path = obj_with(tmp_path, f"Kd 1 0 0\nmap_Kd {target}")
    try:  # opening the FIFO would wait for a writer forever
        proc = render(path, tmp_path, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail("termphong opened the FIFO and waited for a writer")
    err = stderr_of(proc)
    assert proc.returncode == 2 and len(err.strip().splitlines()) == 1, err
    assert "which is a FIFO, not a regular file" in err


def test_a_texture_swapped_for_a_fifo_after_loading_is_refused(tmp_path):
    """textures.py reads only regular files (the renderer asks it again each frame setup)."""
    os.mkfifo(tmp_path / "fifo.png")
    code = ("import sys; from termphong.mesh import textures; "
            "print(textures.problem(sys.argv[1]))")
    try:  # in a child: a regression waits on the FIFO forever
        done = subprocess.run([sys.executable, "-c", code, str(tmp_path / "fifo.png")],
                              capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail("textures.py opened the FIFO and waited for a writer")
    assert "it is a FIFO" in done.stdout and "not a regular file" in done.stdout, done


# --- 4: the content store is checked -----------------------------------------------------


def test_a_chain_entry_with_faces_out_of_range_is_built_again(tmp_path, monkeypatch):
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=4).export(path)
    built = lod.load_or_build(path, True)
    entry = lod.CHAIN_STORE.entry(path, True)
    with np.load(entry) as data:
        arrays = dict(data)
    for i in range(len(built.levels) - 1):
        arrays[f"f{i}"] = arrays[f"f{i}"] + 10**6
    mesh_store.write(entry, arrays)
    fractions: list[float] = []
    again = lod.load_or_build(path, True, fractions.append)
    assert len(fractions) == len(built.levels)  # built again, not read back
    for level in again.levels:
        assert level.mesh.faces.max() < len(level.mesh.positions)


def test_a_render_with_a_poisoned_chain_draws(tmp_path):
    """In a fresh process, the way a user meets it: a chain entry whose faces point past the
    vertices must not reach the rasterizer (it was a SIGSEGV)."""
    env = {**os.environ, "TERMPHONG_CACHE_DIR": str(tmp_path / "cache")}
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=6).export(path)
    first = render(path, tmp_path, env=env)
    assert first.returncode == 0, first.stderr
    entries = list((tmp_path / "cache" / "lod").glob("*.npz"))
    for entry in entries:
        with np.load(entry) as data:
            arrays = {k: v + 10**6 if k.startswith("f") else v for k, v in data.items()}
        mesh_store.write(entry, arrays)
    expected = np.asarray(Image.open(tmp_path / "out.png"))
    proc = render(path, tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "out.png")), expected)


def test_a_stored_mesh_with_bad_arrays_is_parsed_again(tmp_path, monkeypatch):
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(mesh_load, "DISK_CACHE_BYTES", 0)  # this small file is stored too
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=2).export(path)
    good = load_file(path)
    entry = mesh_load.MESH_STORE.entry(path, True)
    for key, bad in (("faces", lambda a: a + 10**6), ("normals", lambda a: a * np.nan),
                     ("faces", lambda a: a.ravel())):
        with np.load(entry) as data:
            arrays = dict(data)
        arrays[key] = bad(arrays[key])
        mesh_store.write(entry, arrays)
        info = path.stat()
        os.utime(path, ns=(info.st_atime_ns, info.st_mtime_ns + 1_000_000))  # memory misses
        mesh = load_file(path)
        np.testing.assert_array_equal(mesh.faces, good.faces)
        np.testing.assert_array_equal(mesh.normals, good.normals)


# --- 8: one decode per image, and a total --------------------------------------------------


def test_materials_sharing_one_image_decode_it_once(tmp_path):
    Image.new("RGB", (256, 256), (200, 40, 10)).save(tmp_path / "shared.png")
    path = gltf_with(tmp_path, [material(f"m{i}", 0) for i in range(12)], ["shared.png"])
    mesh = load_file(path)
    paths = {m.texture_path for m in mesh.materials}
    assert len(mesh.materials) == 12 and len(paths) == 1 and mesh.warnings == ()
    (key,) = paths
    assert textures.load(key) is textures.load(key)


def test_a_files_textures_are_held_to_a_total(tmp_path, monkeypatch):
    monkeypatch.setenv("TERMPHONG_MAX_TEXTURE_PIXELS", str(64 * 64))  # a total of 4 of them
    for i in range(6):
        Image.new("RGB", (64, 64), (40 * i, 0, 0)).save(tmp_path / f"t{i}.png")
    path = gltf_with(tmp_path, [material(f"m{i}", i) for i in range(6)],
                     [f"t{i}.png" for i in range(6)])
    mesh = load_file(path)
    kept = [m for m in mesh.materials if m.texture_path]
    assert len(kept) == 4 and len(mesh.warnings) == 2, mesh.warnings
    assert all("textures together pass 16384 pixels" in w for w in mesh.warnings)


# --- 10, 14, 15, 16: textures that cannot be decoded ---------------------------------------


def broken_images(folder: Path) -> dict[str, str]:
    """name -> what the warning must say, for each way an image file can be broken."""
    Image.new("RGB", (64, 64), (255, 0, 0)).save(folder / "ok.png")
    Image.new("RGB", (64, 64), (255, 0, 0)).save(folder / "ok.jpg")
    png, jpg = (folder / "ok.png").read_bytes(), (folder / "ok.jpg").read_bytes()
    (folder / "empty.png").write_bytes(b"")
    (folder / "trunc.png").write_bytes(png[:len(png) // 2])
    (folder / "trunc.jpg").write_bytes(jpg[:len(jpg) // 2])
    (folder / "corrupt.dds").write_bytes(b"DDS |" + b"\0" * 200)
    Image.new("1", (20000, 20000)).save(folder / "bomb.png")  # 400 Mpx: Pillow refuses it
    Image.new("1", (10000, 10000)).save(folder / "big.png")  # 100 Mpx: Pillow warns
    return {"empty.png": "the file is empty", "trunc.png": "truncated",
            "trunc.jpg": "cannot decode it", "corrupt.dds": "cannot decode it",
            "bomb.png": "400000000 pixels, over the limit of 16777216",
            "big.png": "10000x10000 pixels, over the limit of 16777216"}


@pytest.mark.parametrize("kind", ["obj", "gltf"])
def test_a_broken_texture_warns_and_draws_untextured(tmp_path, kind):
    cases = broken_images(tmp_path)
    for name, reason in cases.items():
        stem = name.replace(".", "_")
        if kind == "obj":
            path = obj_with(tmp_path, f"Kd 1 1 1\nmap_Kd {name}", name=stem)
        else:
            path = gltf_with(tmp_path, [material(stem, 0)], [name], name=f"{stem}.gltf")
        proc = render(path, tmp_path)
        err = stderr_of(proc)
        assert proc.returncode == 0, err
        (line,) = err.strip().splitlines()
        assert line.startswith(f"warning: {path}: texture ") and reason in line, line
        assert line.endswith("drawn without it"), line
        plain = np.asarray(Image.open(tmp_path / "out.png"))
        assert plain.any()  # drawn, untextured


def test_a_textured_gltf_still_draws_its_texture(tmp_path):
    Image.new("RGB", (8, 8), (255, 0, 0)).save(tmp_path / "red.png")
    Image.new("RGB", (8, 8), (255, 255, 255)).save(tmp_path / "white.png")
    reds = termphong.render(termphong.load_scene(
        gltf_with(tmp_path, [material("m", 0, metallicFactor=0)], ["red.png"],
                  name="r.gltf")), 32, 24)
    whites = termphong.render(termphong.load_scene(
        gltf_with(tmp_path, [material("m", 0, metallicFactor=0)], ["white.png"],
                  name="w.gltf")), 32, 24)
    textured = whites[..., 1] - reds[..., 1] > 0.1  # green where white, none where red
    assert textured.sum() > 20
    np.testing.assert_array_equal(reds[..., 0], whites[..., 0])


def test_an_extension_material_keeps_trimeshs_reading(tmp_path):
    """A material that is not metallic-roughness (KHR_materials_pbrSpecularGlossiness) is
    read as trimesh converts it, under its own name."""
    sg = {"name": "sg", "extensions": {"KHR_materials_pbrSpecularGlossiness": {
        "diffuseFactor": [1, 0, 0, 1], "specularFactor": [0.2, 0.2, 0.2],
        "glossinessFactor": 0.5}}}
    path = gltf_with(tmp_path, [sg])
    tree = json.loads(path.read_text())
    tree["extensionsUsed"] = ["KHR_materials_pbrSpecularGlossiness"]
    path.write_text(json.dumps(tree))
    (m,) = load_file(path).materials
    assert m.name == "sg" and m.diffuse[0] > 0.5 > 0.1 > m.diffuse[1] == m.diffuse[2]


def test_the_viewer_on_an_mtl_with_nan_exits_2_before_the_terminal_is_touched(tmp_path):
    from ptyterm import spawn

    path = obj_with(tmp_path, "Kd nan 0 0", name="m")
    with spawn([sys.executable, "-m", "termphong", str(path)], 80, 24) as s:
        assert s.wait_exit(120) == 2
        assert not s.entered_alt_screen
        text = s.raw().decode("utf-8", "replace")
    assert "m.mtl: material m: Kd nan 0 0: NaN where a number belongs" in text, text
    assert "Traceback" not in text, text
