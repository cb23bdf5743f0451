"""Issue 13, files and messages: hostile outputs, inputs and text. Every bad input gives exit
status 2 and one line with control characters escaped; nothing but a regular file is ever
replaced or read; sizes are bounded; a full disk leaves no temporary file."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

import termphong
from conftest import SCENES, mesh_file
from termphong.mesh import MeshError, load_file
from termphong.scene import SceneError, load_scene
from termphong.util.files import NotRegularFile, atomic_write
from termphong.util.text import safe_text

SEED = str(SCENES / "seed.toml")
TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def run(*args: str, cwd=None, env=None, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "termphong", *args], capture_output=True,
                          cwd=cwd, timeout=timeout, env={**os.environ, **(env or {})})


def one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> str:
    """The single stderr line of a bad-input exit, checked: status 2, no escape bytes."""
    err = proc.stderr.decode("utf-8", "replace")
    assert proc.returncode == 2, err
    assert "Traceback" not in err and "Warning" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not any(0x00 <= b < 0x20 and b != 0x0a or b == 0x7f for b in proc.stderr), err
    for needle in needles:
        assert needle in err, err
    return err


@pytest.fixture
def device(tmp_path) -> Path:
    """A private character device like /dev/full (1, 7): a regression replaces this node, never
    the machine's own /dev/full (which an old termphong did turn into a PNG)."""
    node = tmp_path / "dev" / "full"
    node.parent.mkdir()
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    except OSError as exc:
        pytest.skip(f"cannot make a device node here: {exc}")
    return node


def scene_error(tmp_path: Path, text: str, name: str = "s.toml") -> str:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    return str(info.value)


# --- 2: escapes --------------------------------------------------------------------------


def test_safe_text_escapes_controls_and_keeps_unicode():
    assert safe_text("a\x1b]52;c;SGVsbG8=\x07b") == "a\\x1b]52;c;SGVsbG8=\\x07b"
    assert safe_text("\x9b31m\x7f\x00\t\n") == "\\x9b31m\\x7f\\x00\\x09\\x0a"
    assert safe_text("café ✓ 形 \\x1b") == "café ✓ 形 \\x1b"
    assert safe_text(safe_text("\x1b")) == "\\x1b"  # idempotent


@pytest.mark.parametrize("text, needle", [
    ('"\\u001b]0;PWNED\\u0007" = 1\n', 'unknown key "\\x1b]0;PWNED\\x07"'),
    ('shader = "\\u001b]52;c;aGk=\\u0007"\n', 'shader: unknown shader "\\x1b]52;c;aGk=\\x07"'),
    ('[[objects]]\nmesh = "\\u001b[2J.obj"\n', "\\x1b[2J.obj"),
])
def test_scene_text_reaches_stderr_escaped(tmp_path, text, needle):
    scene = tmp_path / "evil.toml"
    scene.write_text(text, encoding="utf-8")
    one_line_error(run("render", str(scene), "-o", str(tmp_path / "x.png")), needle)


def test_mesh_path_with_escapes_is_escaped_in_the_error(tmp_path):
    path = tmp_path / "\x1b]0;x\x07.obj"
    path.write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(MeshError) as info:
        load_file(path)
    assert "\x1b" not in str(info.value) and "\\x1b]0;x\\x07.obj" in str(info.value)


def test_panel_shader_prompt_escapes_plugin_text():
    from termphong.shading import Stage
    from termphong.tui.panel.shader_list import shader_prompt

    model = SimpleNamespace(title="T\x1b]0;t\x07", name="n\x1b", stage=Stage.PIXEL,
                            description="d\x1b]52;c;aGk=\x07")
    head, body = shader_prompt(model, current=True).renderables
    shown = head.plain + body.renderable.plain
    assert "\x1b" not in shown and "\x07" not in shown and "\\x1b]52;c;aGk=\\x07" in shown


# --- 1: outputs ----------------------------------------------------------------------------


def test_output_link_to_a_device_is_refused(tmp_path, device):
    link = tmp_path / "full.png"
    link.symlink_to(device)
    one_line_error(run("render", SEED, "-o", str(link), "--size", "8x6"),
                   "character device", "not a regular file")
    assert stat.S_ISCHR(os.stat(device).st_mode)
    assert link.is_symlink()


def test_output_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "out.png"
    os.mkfifo(fifo)
    one_line_error(run("render", SEED, "-o", str(fifo), "--size", "8x6", timeout=120), "FIFO")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_atomic_write_refuses_every_non_regular_file(tmp_path, device):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for path in (fifo, tmp_path, device):
        with pytest.raises(NotRegularFile):
            atomic_write(path, lambda f: f.write(b"x"))
    assert stat.S_ISCHR(os.stat(device).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dev", "fifo"]  # no temporary left
    assert os.listdir(device.parent) == ["full"]


def test_output_link_to_a_regular_file_is_written_through(tmp_path, warm_shaders):
    target = tmp_path / "real.png"
    target.write_bytes(b"old")
    link = tmp_path / "link.png"
    link.symlink_to(target.name)
    proc = run("render", SEED, "-o", str(link), "--size", "16x12", "--shader", "flat")
    assert proc.returncode == 0, proc.stderr
    assert link.is_symlink() and os.readlink(link) == "real.png"
    assert Image.open(target).size == (16, 12)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.png", "real.png"]


# --- 3: limits -----------------------------------------------------------------------------


def test_a_device_is_never_read(tmp_path):
    # /dev/zero itself is safe to name (reading it changes nothing), but a regression would
    # read it until memory runs out: cap the child's address space.
    def cap() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))

    proc = subprocess.run([sys.executable, "-m", "termphong", "render", "/dev/zero", "-o",
                           str(tmp_path / "x.png")], capture_output=True, timeout=60,
                          preexec_fn=cap)
    one_line_error(proc, "/dev/zero", "regular files")


def test_a_fifo_scene_is_not_opened(tmp_path):
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    try:  # opening a FIFO for reading would wait for a writer: a subprocess, bounded
        proc = run("render", str(fifo), "-o", str(tmp_path / "x.png"), timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("termphong opened the FIFO and waited for a writer")
    one_line_error(proc, "scene.toml", "FIFO")


def test_scene_size_limit_and_its_override(tmp_path, monkeypatch):
    path = tmp_path / "big.toml"
    path.write_text(f'title = "{"x" * (1 << 20)}"\n')
    with pytest.raises(SceneError, match=r"over the limit of 1048576 .*TERMPHONG_MAX_SCENE_BYTES"):
        load_scene(path)
    monkeypatch.setenv("TERMPHONG_MAX_SCENE_BYTES", str(2 << 20))
    assert len(load_scene(path).title) == 1 << 20


def test_mesh_byte_and_face_limits(monkeypatch):
    bunny = mesh_file("suzanne.obj")
    monkeypatch.setenv("TERMPHONG_MAX_MESH_BYTES", "1000")
    with pytest.raises(MeshError, match="over the limit of 1000 .*TERMPHONG_MAX_MESH_BYTES"):
        load_file(bunny)
    monkeypatch.delenv("TERMPHONG_MAX_MESH_BYTES")
    monkeypatch.setenv("TERMPHONG_MAX_FACES", "100")
    with pytest.raises(MeshError, match=r"\d+ faces, over the limit of 100"):
        load_file(bunny)
    monkeypatch.delenv("TERMPHONG_MAX_FACES")
    assert load_file(bunny).triangles > 100


def test_object_and_triangle_limits(tmp_path):
    many = "[[objects]]\n" * 1001
    assert "objects: 1001 objects, over the limit of 1000" in scene_error(tmp_path, many)
    heavy = '[[objects]]\nmesh = "sphere"\nsegments = [1024, 1024]\n' * 2
    assert "triangles in all, over the limit of 2000000" in scene_error(tmp_path, heavy)


def test_a_bad_limit_override_is_bad_input(tmp_path):
    one_line_error(run("render", SEED, "-o", str(tmp_path / "x.png"),
                       env={"TERMPHONG_MAX_SCENE_BYTES": "lots"}),
                   "TERMPHONG_MAX_SCENE_BYTES", "positive whole number")


# --- 12, 15: mesh text and links ----------------------------------------------------------

LATIN1 = {
    "obj": b"# caf\xe9 cr\xe8me\n" + TRIANGLE.encode(),
    "off": b"OFF\n# caf\xe9\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    "ply": (b"ply\nformat ascii 1.0\ncomment caf\xe9\nelement vertex 3\nproperty float x\n"
            b"property float y\nproperty float z\nelement face 1\n"
            b"property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
            b"3 0 1 2\n"),
}


@pytest.mark.parametrize("kind", sorted(LATIN1))
def test_a_latin1_mesh_loads_without_charset_detection(tmp_path, kind):
    path = tmp_path / f"latin1.{kind}"
    path.write_bytes(LATIN1[kind])
    code = ("import sys; sys.modules['charset_normalizer'] = None\n"  # as if not installed
            "from termphong.mesh import load_file\n"
            f"m = load_file({str(path)!r}); print(m.triangles, m.positions.tolist())")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split(" ", 1)[0] == "1"
    assert sorted(map(tuple, load_file(path).positions)) == [(0, 0, 0), (0, 1, 0), (1, 0, 0)]


def test_a_linked_mesh_takes_its_type_from_the_link(tmp_path):
    blob = tmp_path / "blob"
    blob.write_text(TRIANGLE)
    (tmp_path / "tri.obj").symlink_to("blob")
    assert load_scene(tmp_path / "tri.obj").objects[0].mesh_path == tmp_path / "tri.obj"
    scene = tmp_path / "s.toml"
    scene.write_text('[[objects]]\nmesh = "tri.obj"\n')
    assert load_scene(scene).objects[0].mesh_path == tmp_path / "tri.obj"


# --- 13, 16, 17: messages -------------------------------------------------------------------


@pytest.mark.parametrize("value", ["[" * 600 + "]" * 600, "{a = " * 600 + "1" + "}" * 600])
def test_deep_nesting_is_bad_input(tmp_path, value):
    scene = tmp_path / "deep.toml"
    scene.write_text(f"x = {value}\n")
    one_line_error(run("render", str(scene), "-o", str(tmp_path / "x.png")),
                   "deep.toml: invalid TOML: arrays or tables nested too deeply")


def test_huge_coordinates_give_one_line_and_no_warnings(tmp_path):
    mesh = tmp_path / "far.obj"
    mesh.write_text("v 1e308 0 0\nv -1e308 0 0\nv 0 1e308 0\nf 1 2 3\n")
    one_line_error(run("render", str(mesh), "-o", str(tmp_path / "x.png")),
                   "far.obj: coordinates up to 1e308: at most 1e12")


def test_nan_coordinates_are_named(tmp_path):
    mesh = tmp_path / "nan.obj"
    mesh.write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(SceneError, match="1 vertex has NaN or infinite coordinates"):
        load_scene(mesh)


def test_tiny_scale_is_refused_with_its_bound(tmp_path):
    msg = scene_error(tmp_path, "[[objects]]\nscale = 1e-300\n")
    assert "objects[0].scale: expected a number or [x, y, z], each >= 1e-6 and < 1e6" in msg


def test_a_bad_shader_in_a_scene_names_the_file(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('shader = "phnog"\n')
    one_line_error(run("render", str(scene), "-o", str(tmp_path / "x.png")),
                   f'{scene}: shader: unknown shader "phnog"; did you mean "phong"?')


def test_a_mesh_error_in_a_scene_names_scene_key_and_mesh(tmp_path):
    (tmp_path / "bad.obj").write_text("v 0 0 0\n")
    msg = scene_error(tmp_path, '[[objects]]\n[[objects]]\nmesh = "bad.obj"\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}: objects[1].mesh: ") and "bad.obj: " in msg


@pytest.mark.parametrize("text, needle", [
    ('[[objects]]\nmaterial = { mix = ["jade", "ruby"], ambient = [1, 1, 1] }\n',
     'objects[0].material: unknown key "ambient"; it belongs in a custom material'),
    ("fov = 30\n", 'unknown key "fov"; it belongs in [camera]'),
    ("[camera]\nlamp = 0\n", 'camera: unknown key "lamp"; it belongs in [[lights]]'),
])
def test_a_misplaced_key_says_where_it_belongs(tmp_path, text, needle):
    msg = scene_error(tmp_path, text)
    assert needle in msg and "did you mean" not in msg


def test_a_datetime_is_shown_as_toml(tmp_path):
    msg = scene_error(tmp_path, "title = 1979-05-27T07:32:00Z\n")
    assert "found 1979-05-27T07:32:00+00:00 (a date or time)" in msg and "datetime." not in msg


@pytest.mark.parametrize("args, needle", [
    ((), "termphong render: the following arguments are required: scene, -o/--output "
         "(see termphong render --help)"),
    (("x.toml", "-o", "x.png", "--size", "big"), "argument --size: expected WIDTHxHEIGHT"),
])
def test_argparse_errors_take_one_line(args, needle):
    one_line_error(run("render", *args), needle)


def test_viewer_argparse_error_is_one_line():
    one_line_error(run("--colors", "\x1b[31m"), "invalid choice: '\\x1b[31m'")


def test_a_near_plane_that_empties_the_frame_is_refused(tmp_path):
    msg = scene_error(tmp_path, "[camera]\nnear = 1e-30\n")
    assert "camera.near: near (1e-30) must be at least far / 1e9 (1e-7)" in msg


def test_a_tiny_mesh_frames_within_the_depth_bound(tmp_path):
    mesh = tmp_path / "speck.obj"
    mesh.write_text("v 0 0 0\nv 1e-9 0 0\nv 0 1e-9 0\nf 1 2 3\n")
    cam = load_scene(mesh).camera
    assert cam.near * 1e9 >= cam.far
    saved = tmp_path / "speck.toml"
    termphong.scene.save_scene(load_scene(mesh), saved)
    assert load_scene(saved).camera == cam


@pytest.mark.parametrize("args, needle", [
    (("--time", "1e308"), "argument --time: must be a number from -1e9 to 1e9"),
    (("--frames", "3", "--fps", "1e-300"), "end at scene time 2e300: at most 1e9 seconds"),
])
def test_times_that_cannot_give_a_picture_are_refused(tmp_path, args, needle):
    one_line_error(run("render", SEED, "-o", str(tmp_path / "x.png"), *args), needle)
    assert not list(tmp_path.iterdir())


# --- 14: a full disk ------------------------------------------------------------------------


@pytest.fixture
def full_disk(tmp_path):
    """A 64 KB tmpfs filled to the last byte (needs root; skipped elsewhere)."""
    mount = tmp_path / "full"
    mount.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    try:
        fd = os.open(mount / "filler", os.O_WRONLY | os.O_CREAT)
        try:
            while os.write(fd, b"\0" * 4096):
                pass
        except OSError:  # ENOSPC: full
            pass
        finally:
            os.close(fd)
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_bench_on_a_full_disk_says_so_and_leaves_nothing(full_disk, monkeypatch, capsys):
    from termphong.bench import sweep

    monkeypatch.setattr(sweep, "run", lambda plan, models: [])  # nothing to measure: write
    monkeypatch.setattr(sweep, "savings", lambda rows: [])
    status = sweep.main(["--quick", "--no-chart", "--no-ao", "--shader", "flat", "--out",
                         str(full_disk)])
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.strip().splitlines() == [
        f"termphong bench: {full_disk / 'results.csv'}: cannot write: No space left on device"]
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler"]


def test_render_on_a_full_disk_leaves_nothing(full_disk, warm_shaders):
    out = full_disk / "x.npy"
    one_line_error(run("render", SEED, "-o", str(out), "--size", "64x48", "--shader", "flat"),
                   "cannot write: No space left on device")
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler"]


def test_a_frame_written_through_a_link_reads_back(tmp_path, seed_scene, warm_shaders):
    target = tmp_path / "frame.npy"
    (tmp_path / "link.npy").symlink_to(target)
    termphong.save_image(termphong.render(seed_scene, 8, 6, shader="flat"),
                         tmp_path / "link.npy")
    assert np.array_equal(np.load(target), termphong.render(seed_scene, 8, 6, shader="flat"))


# --- glTF references: external buffers and images -------------------------------------------


def gltf_box(folder: Path, name: str = "box.gltf", **uris: str) -> Path:
    """trimesh's box as a .gltf with external buffers (gltf_buffer_0.bin, _1.bin beside it);
    `buffer=` renames the second buffer's URI, `image=` adds an image by URI."""
    import json

    import trimesh

    files = trimesh.exchange.gltf.export_gltf(trimesh.Scene(trimesh.creation.box()))
    tree = json.loads(files.pop("model.gltf"))
    for file, data in files.items():
        (folder / file).write_bytes(data)
    if "buffer" in uris:
        tree["buffers"][1]["uri"] = uris["buffer"]
    if "image" in uris:
        tree["images"] = [{"uri": uris["image"]}]
    path = folder / name
    path.write_text(json.dumps(tree))
    return path


def gltf_error(path: Path) -> str:
    with pytest.raises(MeshError) as info:
        load_file(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)
    return info.value.reason


def test_a_gltf_with_external_buffers_loads(tmp_path):
    (tmp_path / "models").mkdir()
    mesh = load_file(gltf_box(tmp_path / "models"))
    assert mesh.triangles == 12 and mesh.warnings == ()
    assert sorted(map(tuple, mesh.positions.round(6))) == sorted(
        (x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5))
    # a reference out of the glTF's folder (a user's own ../textures layout) is read too
    (tmp_path / "models" / "up").mkdir()
    path = gltf_box(tmp_path / "models" / "up", buffer="../common.bin")
    (path.parent / "gltf_buffer_1.bin").rename(tmp_path / "models" / "common.bin")
    assert load_file(path).triangles == 12


@pytest.mark.parametrize("kind, uri, reason", [
    ("missing", "nope.bin", "references nope.bin, which is missing"),
    ("missing", "x\x1b]0;y.bin", "references x\\x1b]0;y.bin, which is missing"),
    ("directory", "sub", "references sub, which is a directory, not a regular file"),
    ("absolute", "/dev/zero", "references /dev/zero, which is not a relative path"),
    ("absolute", "file:///etc/passwd", "references file:///etc/passwd, which is not a relative"),
])
def test_a_bad_gltf_buffer_is_one_line(tmp_path, kind, uri, reason):
    (tmp_path / "sub").mkdir()
    assert gltf_error(gltf_box(tmp_path, buffer=uri)).startswith(reason)


def test_gltf_references_count_toward_the_byte_limit(tmp_path, monkeypatch):
    path = gltf_box(tmp_path)
    total = sum(os.path.getsize(tmp_path / n) for n in
                ("box.gltf", "gltf_buffer_0.bin", "gltf_buffer_1.bin"))
    monkeypatch.setenv("TERMPHONG_MAX_MESH_BYTES", str(total - 1))
    assert gltf_error(path) == (
        f"references gltf_buffer_1.bin, which is 96 bytes: {total} bytes with the file, over "
        f"the limit of {total - 1} (raise it with TERMPHONG_MAX_MESH_BYTES)")
    monkeypatch.setenv("TERMPHONG_MAX_MESH_BYTES", str(total))
    assert load_file(path).triangles == 12


def test_a_gltf_image_is_checked_and_a_missing_one_warned(tmp_path):
    (tmp_path / "sub").mkdir()
    assert gltf_error(gltf_box(tmp_path, "a.gltf", image="sub")) == (
        "references sub, which is a directory, not a regular file")  # trimesh would go on
    mesh = load_file(gltf_box(tmp_path, "b.gltf", image="gone.png"))
    assert mesh.triangles == 12 and mesh.warnings == ("image gone.png not found: drawn without it",)


def test_a_gltf_that_is_not_json_never_reads_model_gltf_beside_it(tmp_path):
    gltf_box(tmp_path, "model.gltf")  # trimesh's second guess would load this box
    bad = tmp_path / "bad.gltf"
    bad.write_text("{not json")
    assert gltf_error(bad).startswith("cannot read mesh: not glTF: invalid JSON: Expecting")


@pytest.mark.parametrize("field", ["buffer", "image"])
def test_a_gltf_referencing_a_fifo_is_refused_without_opening_it(tmp_path, field):
    os.mkfifo(tmp_path / "fifo.bin")
    path = gltf_box(tmp_path, **{field: "fifo.bin"})
    try:  # opening the FIFO would wait for a writer: a subprocess, bounded
        proc = run("render", str(path), "-o", str(tmp_path / "x.png"), timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail("termphong opened the FIFO and waited for a writer")
    one_line_error(proc, f"{path}: references fifo.bin, which is a FIFO, not a regular file")
    assert not (tmp_path / "x.png").exists()
