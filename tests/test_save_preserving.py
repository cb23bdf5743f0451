"""Saving over a scene file edits it in place: its comments, key order, blank lines and number
spellings stay, only what the scene changed is rewritten, and the file loads back equal."""

from __future__ import annotations

import asyncio
import dataclasses
import difflib
import shutil
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from termphong.scene import (
    Light,
    MaterialSpec,
    Scene,
    SceneError,
    bundled_names,
    load_scene,
    save_scene,
    scenes_dir,
)
from termphong.scene.materials import PRESETS
from termphong.scene.toml_edit import TomlFile
from termphong.scene.toml_out import HEADER

ISSUE = """\
# My lecture scene: keep the gold one on the left!
background = [0.1, 0.1, 0.1]   # dark grey for the projector
[[objects]]
mesh = "sphere"   # the subject
material = "gold"
"""

# Every comment that belongs to one table names it ("box", "fill light"), so a test can tell
# which comments must go with a removed table and which must stay.
HAND = """\
# A hand-written scene: comments everywhere, odd spellings of numbers.

title = "hand"          # the title
background = [0.10, 1e-1, 0]   # integers for floats, 1e-1, 0.10
shininess_scale = 128          # the default, written out
camera.fov = 45                # dotted: the default fov

[[lights]]   # about the key light
position = [4, 6, +10]
diffuse = [ 0.8 ,0.8, 0.8 ]  # about the key light's odd spacing

# about the fill light
[[lights]]
position = [-4.0, 2.0, 1e1]
lamp = 0

# the objects follow

# about the ball
[[objects]]
name = "ball"
mesh = "sphere"
# about the ball's material
material = { ambient = [0.10, 0.05, 0], diffuse = [1e-1, 0.5, 0.50], specular = [1, 1, 1], shininess = 0.25 }
position = [ -1.5, 0, 0 ]  # about the ball's place

# about the box
[[objects]]
name = "box"
mesh = "cube"
material = "gold"   # about the box: gold
scale = [1, 2.0, 1]
axis = [0, 1, 1]     # about the box: not normalised
angle = 3e1

# about the pyramid
[[objects]]
mesh = "pyramid"
material = {mix = ["emerald", "jade"]}   # about the pyramid: t left at its default
position = [1.5, 0, 0]

# trailing words about the whole scene
"""  # noqa: E501
HAND_TABLES = ["key light", "fill light", "ball", "box", "pyramid"]
LIGHT_NAMES = HAND_TABLES[:2]


def write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def changes(before: str, after: str) -> list[str]:
    """The lines a diff removes ('-') and adds ('+')."""
    return [line.rstrip("\n") for line in difflib.ndiff(before.splitlines(True),
                                                       after.splitlines(True))
            if line[:1] in "+-"]


def saved(scene: Scene, path: Path) -> str:
    save_scene(scene, path)
    assert load_scene(path) == scene
    return path.read_text(encoding="utf-8")


def bundled_copy(tmp_path: Path, name: str) -> Path:
    for asset in scenes_dir().iterdir():  # the meshes and textures the scenes name
        if asset.suffix != ".toml" and asset.is_file():
            shutil.copy(asset, tmp_path / asset.name)
    return write(tmp_path, (scenes_dir() / f"{name}.toml").read_text("utf-8"), f"{name}.toml")


# ---------------------------------------------------------------------------- unchanged


@pytest.mark.parametrize("name", bundled_names())
def test_a_bundled_scene_saved_unchanged_is_byte_identical(tmp_path: Path, name: str) -> None:
    path = bundled_copy(tmp_path, name)
    before = path.read_bytes()
    save_scene(load_scene(path), path)
    assert path.read_bytes() == before


CRLF = '# c\r\ntitle = "x"  # t\r\n\r\n[[objects]]\r\nmesh = "cube"\r\n'


@pytest.mark.parametrize("text", [ISSUE, HAND, "", "# only a comment\n", "title = 'x'", CRLF,
                                  '[[objects]]\nmesh = "cube"'],
                         ids=["issue", "hand", "empty", "comment", "no-newline", "crlf",
                              "header-first"])
def test_a_scene_saved_unchanged_is_byte_identical(tmp_path: Path, text: str) -> None:
    path = tmp_path / "scene.toml"
    path.write_bytes(text.encode("utf-8"))
    save_scene(load_scene(path), path)
    assert path.read_bytes() == text.encode("utf-8")


def test_a_crlf_file_stays_crlf(tmp_path: Path) -> None:
    path = tmp_path / "scene.toml"
    path.write_bytes(CRLF.encode())
    scene = load_scene(path)
    scene.title = "y"
    scene.objects[0].spin = 3.0
    scene.lights.append(Light())
    save_scene(scene, path)
    data = path.read_bytes().decode()
    assert load_scene(path) == scene
    assert data.startswith('# c\r\ntitle = "y"  # t\r\n') and "\n" not in data.replace("\r\n", "")


def test_the_blocks_give_the_text_back() -> None:
    """Headers are found outside strings and arrays only; every byte lands in one block."""
    text = ('title = """\n[not a header]\n# nor a comment\n"""\nbackground = [\n  0.1,  # r\n'
            "  0.2,\n  0.3,\n]\n\n# the camera's comment\n[camera]  # its header comment\n"
            "position = [0, 0, 9]\n")
    toml = TomlFile(text)
    assert toml.text() == text
    assert [(b.name, b.lead) for b in toml.blocks] == [(None, ""),
                                                       ("camera", "# the camera's comment\n")]


# ---------------------------------------------------------------------------- edits


def test_the_issue_example_keeps_its_comments_through_a_material_edit(tmp_path: Path) -> None:
    path = write(tmp_path, ISSUE)
    scene = load_scene(path)
    scene.objects[0].material = MaterialSpec("preset", preset="silver")
    after = saved(scene, path)
    assert changes(ISSUE, after) == ['- material = "gold"', '+ material = "silver"']


@pytest.mark.parametrize("name", bundled_names())
def test_a_material_edit_touches_only_its_line(tmp_path: Path, name: str) -> None:
    path = bundled_copy(tmp_path, name)
    before = path.read_text("utf-8")
    scene = load_scene(path)
    obj = scene.objects[-1]
    old = obj.material
    obj.material = MaterialSpec("preset", preset="ruby" if old.preset != "ruby" else "jade")
    diff = changes(before, saved(scene, path))
    assert len(diff) == 2 and diff[0].startswith("- material = ")
    assert diff[1].startswith(f'+ material = "{obj.material.preset}"')
    if "#" in diff[0]:  # a comment after the value stays, in its column
        assert diff[1].index("#") == diff[0].index("#")
        assert diff[1].split("#", 1)[1] == diff[0].split("#", 1)[1]


def test_a_diffuse_component_edit_rewrites_only_that_number(tmp_path: Path) -> None:
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    ball = scene.objects[0]
    custom = dataclasses.replace(ball.material.custom, diffuse=(0.1, 0.5, 0.75))
    ball.material = MaterialSpec("custom", custom=custom)
    diff = changes(HAND, saved(scene, path))
    line = ("material = { ambient = [0.10, 0.05, 0], diffuse = [1e-1, 0.5, 0.50], "
            "specular = [1, 1, 1], shininess = 0.25 }")
    assert diff == ["- " + line, "+ " + line.replace("0.50]", "0.75]")]


def test_a_changed_float_is_written_with_the_fewest_digits(tmp_path: Path) -> None:
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    scene.camera.fov = 100 / 3
    scene.background = (0.1, 0.1, 0.1 + 0.2)
    diff = changes(HAND, saved(scene, path))
    assert diff == [
        "- background = [0.10, 1e-1, 0]   # integers for floats, 1e-1, 0.10",
        "+ background = [0.10, 1e-1, 0.30000000000000004] # integers for floats, 1e-1, 0.10",
        "- camera.fov = 45                # dotted: the default fov",
        "+ camera.fov = 33.333333333333336 # dotted: the default fov",
    ]


def test_a_key_at_its_default_stays_as_written(tmp_path: Path) -> None:
    """Written defaults stay written, absent ones stay absent; a value set back to its default
    is rewritten where it is, not removed."""
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    scene.title = "renamed"
    scene.objects[2].material.mix_a = "ruby"
    scene.lights[1].lamp = 0.25  # the default, written as 0 in the file
    after = saved(scene, path)
    assert "shininess_scale = 128          # the default, written out\n" in after
    assert "camera.fov = 45 " in after and "near" not in after and "[camera]" not in after
    assert 'name = "pyramid"' not in after  # the name the mesh gives it stays implicit
    pyramid = '# about the pyramid: t left at its default'
    assert changes(HAND, after) == [
        '- title = "hand"          # the title',
        '+ title = "renamed"       # the title',
        "- lamp = 0", "+ lamp = 0.25",
        f'- material = {{mix = ["emerald", "jade"]}}   {pyramid}',
        f'+ material = {{mix = ["ruby", "jade"]}}      {pyramid}',
    ]
    scene.objects[2].material.t = 0.25
    assert changes(after, saved(scene, path)) == [
        f'- material = {{mix = ["ruby", "jade"]}}      {pyramid}',
        f'+ material = {{mix = ["ruby", "jade"], t = 0.25}} {pyramid}',
    ]


def test_a_removed_object_or_light_takes_its_table_and_comment(tmp_path: Path) -> None:
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    del scene.objects[1]
    del scene.lights[1]
    after = saved(scene, path)
    box = HAND[HAND.index("# about the box"):HAND.index("# about the pyramid")]
    fill = HAND[HAND.index("# about the fill light"):HAND.index("# the objects follow")]
    assert after == HAND.replace(box, "").replace(fill, "")


def test_an_added_light_follows_the_last_light(tmp_path: Path) -> None:
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    scene.lights.append(Light(position=(1.0, 2.0, 3.0), lamp=0.0))
    after = saved(scene, path)
    new = "\n[[lights]]\nposition = [1.0, 2.0, 3.0]\nlamp = 0.0\n"
    assert after == HAND.replace("lamp = 0\n", "lamp = 0\n" + new, 1)


def test_added_tables_keep_their_order_even_when_alike(tmp_path: Path) -> None:
    text = '[[objects]]\nmesh = "cube"\n\n[[lights]]\nposition = [0, 0, 5]\n'
    path = write(tmp_path, text)
    scene = load_scene(path)
    for x in (1.0, 1.0, 2.0):
        scene.lights.append(Light(position=(x, 0.0, 0.0)))
    new = "".join(f"\n[[lights]]\nposition = [{x}, 0.0, 0.0]\n" for x in (1.0, 1.0, 2.0))
    assert saved(scene, path) == text + new


def test_lights_where_the_file_has_none(tmp_path: Path) -> None:
    """The issue's example lights with the default light: a second one writes both, before
    the objects (where a new file has them)."""
    path = write(tmp_path, ISSUE)
    scene = load_scene(path)
    scene.lights.append(Light(position=(1.0, 2.0, 3.0)))
    lights = ("\n[[lights]]\nposition = [4.0, 6.0, 10.0]\n"
              "\n[[lights]]\nposition = [1.0, 2.0, 3.0]\n")
    assert saved(scene, path) == ISSUE.replace("[[objects]]", lights + "\n[[objects]]")
    scene.lights = []
    assert saved(scene, path) == ISSUE.replace("[[objects]]", "lights = []\n\n[[objects]]")


def test_a_new_table_goes_where_its_section_belongs(tmp_path: Path) -> None:
    path = write(tmp_path, ISSUE)
    scene = load_scene(path)
    scene.camera.fov = 30.0
    scene.ambient_occlusion.method = "ssao"
    after = saved(scene, path)
    assert after == ISSUE.replace(
        "[[objects]]", "\n[camera]\nposition = [0.0, 0.0, 8.0]\ntarget = [0.0, 0.0, 0.0]\n"
        "fov = 30.0\n\n[[objects]]") + '\n[ambient_occlusion]\nmethod = "ssao"\n'


def test_inline_tables_and_arrays_of_them_are_edited_in_place(tmp_path: Path) -> None:
    text = ("camera = { position = [0, 0, 9], target = [0, 0, 0] }  # inline\n"
            "lights = [{ position = [1, 2, 3] }, { position = [4, 5, 6], lamp = 0 }]\n")
    path = write(tmp_path, text)
    scene = load_scene(path)
    scene.camera.fov = 50.0
    scene.lights[1].position = (4.0, 5.5, 6.0)
    scene.lights.append(Light())
    assert saved(scene, path) == (
        "camera = { position = [0, 0, 9], target = [0, 0, 0], fov = 50.0 } # inline\n"
        "lights = [{ position = [1, 2, 3] }, { position = [4, 5.5, 6], lamp = 0 }, "
        "{ position = [4.0, 6.0, 10.0] }]\n")
    del scene.lights[0]
    assert saved(scene, path) == (
        "camera = { position = [0, 0, 9], target = [0, 0, 0], fov = 50.0 } # inline\n"
        "lights = [{ position = [4, 5.5, 6], lamp = 0 }, { position = [4.0, 6.0, 10.0] }]\n")


def test_file_material_edits_in_sub_tables(tmp_path: Path, monkeypatch) -> None:
    """An [[objects]] table's own sub-tables: edited in place, a key added before them, and
    gone with the comment above them when a preset replaces the file's materials."""
    from test_panel import TWO_MTL, TWO_OBJ

    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "two.obj").write_text(TWO_OBJ)
    (tmp_path / "two.mtl").write_text(TWO_MTL)
    text = ('[[objects]]\nmesh = "two.obj"   # the mesh\nspin = 10\n\n'
            "# edits of the file's own\n[objects.file_materials.red]\n"
            "diffuse = [0.8, 0.5, 0.1]   # greener\n\n"
            '[objects.file_materials."[b]blue"]\nexponent = 9\n')
    path = write(tmp_path, text)
    scene = load_scene(path)
    edits = scene.objects[0].material.file_edits
    scene.objects[0].material.file_edits = {
        "red": dataclasses.replace(edits["red"], diffuse=(0.8, 0.6, 0.1))}
    scene.objects[0].angle = 5.0
    after = saved(scene, path)
    assert after == ('[[objects]]\nmesh = "two.obj"   # the mesh\nspin = 10\nangle = 5.0\n\n'
                     "# edits of the file's own\n[objects.file_materials.red]\n"
                     "diffuse = [0.8, 0.6, 0.1]   # greener\n")
    scene.objects[0].material = MaterialSpec("preset", preset="gold")
    assert saved(scene, path) == ('[[objects]]\nmesh = "two.obj"   # the mesh\nspin = 10\n'
                                  'angle = 5.0\nmaterial = "gold"\n')


# ---------------------------------------------------------------------------- the file on disk


def test_the_file_as_it_is_on_disk_now_is_edited(tmp_path: Path) -> None:
    """Changed by another program since it was loaded: its new text is the base; the scene's
    values win (the saved file loads as the scene), its new comment stays."""
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    elsewhere = HAND.replace("camera.fov = 45 ", "camera.fov = 60 ") + "# added in an editor\n"
    path.write_text(elsewhere)
    scene.title = "viewer"
    after = saved(scene, path)
    assert after.endswith("# added in an editor\n")
    assert changes(elsewhere, after) == [
        '- title = "hand"          # the title', '+ title = "viewer"        # the title',
        "- camera.fov = 60                # dotted: the default fov",
        "+ camera.fov = 45.0              # dotted: the default fov",
    ]


@pytest.mark.parametrize("text", ["x = [1,", "x = 1\n", "\xff"], ids=["toml", "schema", "utf8"])
def test_a_file_that_is_no_scene_now_is_left_alone(tmp_path: Path, text: str) -> None:
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(SceneError) as info:
        save_scene(scene, path)
    assert str(info.value).startswith(f"{path}: not saved: the file there is not a scene "
                                      "termphong loads, so it is left as it is")
    assert path.read_bytes() == text.encode("latin-1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_an_edit_that_misses_saves_a_new_file_rather_than_another_scene(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import termphong.scene.save as save

    path = write(tmp_path, HAND)
    scene = load_scene(path)
    scene.title = "edited"
    monkeypatch.setattr(save, "edit_toml", lambda text, *args: text)  # an edit that misses
    save_scene(scene, path)
    assert load_scene(path) == scene
    assert path.read_text("utf-8").startswith(HEADER + "\ntitle = \"edited\"\n")


def test_the_recovery_file_is_written_whole(tmp_path: Path) -> None:
    """Over a recovery file that no longer loads (it stays for a look by hand when a restore
    fails), kept edits are written: a recovery file is written whole, never edited."""
    from termphong.tui.recovery import Recovery

    scene = load_scene(write(tmp_path, HAND))
    scene.title = "kept"
    recovery = Recovery.of(scene, tmp_path / "recovery")
    recovery.path.parent.mkdir()
    recovery.path.write_text("not [toml")
    recovery.keep(scene)
    assert recovery.load() == scene


# ---------------------------------------------------------------------------- random edits


edit = st.one_of(
    st.tuples(st.just("preset"), st.integers(0, 9), st.sampled_from(sorted(PRESETS))),
    st.tuples(st.just("diffuse"), st.integers(0, 9), st.integers(0, 2), st.floats(0.0, 1.0)),
    st.tuples(st.just("position"), st.integers(0, 9), st.floats(-5.0, 5.0)),
    st.tuples(st.just("remove_object"), st.integers(0, 9)),
    st.tuples(st.just("remove_light"), st.integers(0, 9)),
    st.tuples(st.just("add_light"), st.floats(-9.0, 9.0)),
    st.tuples(st.just("title"), st.text(max_size=8)),
    st.tuples(st.just("fov"), st.floats(1.0, 170.0)),
)


def _apply(scene: Scene, names: list[str], lights: list[str], change: tuple) -> None:
    """One edit as the viewer's panel makes it; `names`, `lights` follow the tables."""
    kind, *args = change
    objs = scene.objects
    if kind in ("preset", "diffuse", "position", "remove_object") and not objs:
        return
    if kind == "preset":
        objs[args[0] % len(objs)].material = MaterialSpec("preset", preset=args[1])
    elif kind == "diffuse":
        obj = objs[args[0] % len(objs)]
        diffuse = list(obj.material.resolve().diffuse)
        diffuse[args[1]] = args[2]
        custom = dataclasses.replace(obj.material.resolve(), diffuse=tuple(diffuse))
        obj.material = MaterialSpec("custom", custom=custom)
    elif kind == "position":
        obj = objs[args[0] % len(objs)]
        obj.position = (obj.position[0], args[1], obj.position[2])
    elif kind == "remove_object":
        del names[args[0] % len(objs)], objs[args[0] % len(objs)]
    elif kind == "remove_light" and scene.lights:
        i = args[0] % len(scene.lights)
        del lights[i], scene.lights[i]
    elif kind == "add_light":  # unlike every light of HAND in all its keys
        grey = (0.3, 0.3, 0.3)
        scene.lights.append(Light((args[0], 1.0, 2.0), grey, grey, grey, lamp=0.1))
        lights.append("new")
    elif kind == "title":
        scene.title = args[0]
    elif kind == "fov":
        scene.camera.fov = args[0]


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(edit, max_size=6), saves=st.integers(1, 2))
def test_random_edits_load_back_equal_and_keep_the_comments_of_what_stays(
        tmp_path: Path, edits: list[tuple], saves: int) -> None:
    path = write(tmp_path, HAND)
    scene = load_scene(path)
    names, lights = ["ball", "box", "pyramid"], list(LIGHT_NAMES)
    for n, change in enumerate(edits):
        _apply(scene, names, lights, change)
        if saves == 2 and n == len(edits) // 2:
            saved(scene, path)  # a save between the edits: the second edits the first's text
    text = saved(scene, path)
    kept = set(names) | set(lights)
    for line in HAND.splitlines():
        if "#" in line and any(f"about the {t}" in line for t in HAND_TABLES):
            table = next(t for t in HAND_TABLES if f"about the {t}" in line)
            comment = line[line.index("#"):]
            assert (comment in text) == (table in kept), (comment, kept)
        elif line.startswith("#"):
            assert line in text
    before = path.read_bytes()
    save_scene(load_scene(path), path)
    assert path.read_bytes() == before


# ---------------------------------------------------------------------------- the viewer


def test_the_viewer_saves_a_material_edit_as_one_changed_line(tmp_path: Path) -> None:
    """Through the real app: the panel's preset picker, then ctrl+s; the file keeps all."""
    from textual.widgets import Select

    from termphong.tui.app import TermphongApp
    from termphong.tui.options import ViewerOptions
    from termphong.tui.panel import Panel

    path = write(tmp_path, ISSUE)
    names = list(PRESETS)
    after_gold = names[names.index("gold") + 1]

    async def run() -> None:
        app = TermphongApp(load_scene(path), ViewerOptions(paused=True,
                                                           color_reason="truecolor: test"))
        async with app.run_test(size=(120, 60)) as pilot:
            await pilot.press("f2")
            await _until(pilot, lambda: bool(app.query(Panel)) and app.query_one(Panel).display)
            picker = app.query_one(Panel).query_one("#preset", Select)
            picker.focus()
            await pilot.pause()
            await pilot.press("enter", "down", "enter")
            await _until(pilot, lambda: app.scene.objects[0].material.preset == after_gold)
            assert app.dirty
            await pilot.press("ctrl+s")
            await _until(pilot, lambda: not app.dirty)

    asyncio.run(run())
    after = path.read_text("utf-8")
    assert changes(ISSUE, after) == ['- material = "gold"', f'+ material = "{after_gold}"']


async def _until(pilot, condition, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "the condition never held"
        await pilot.pause(0.02)


def test_the_viewer_leaves_a_file_broken_on_disk_alone(tmp_path: Path) -> None:
    """ctrl+s over a file that stopped being a scene since it was loaded: nothing is written,
    the viewer says why and keeps its edits unsaved."""
    from termphong.tui.app import TermphongApp
    from termphong.tui.options import ViewerOptions

    path = write(tmp_path, ISSUE)
    broken = ISSUE.replace('material = "gold"', 'material = "gold')  # a string left open

    async def run() -> list[str]:
        app = TermphongApp(load_scene(path), ViewerOptions(paused=True,
                                                           color_reason="truecolor: test"))
        async with app.run_test(size=(120, 60)) as pilot:
            app.scene.background = (0.5, 0.1, 0.1)
            app.scene_edited()
            path.write_text(broken)
            await pilot.press("ctrl+s")
            await _until(pilot, lambda: bool(app._notifications))  # noqa: SLF001
            assert app.dirty
            return [str(n.message) for n in app._notifications]  # noqa: SLF001

    messages = asyncio.run(run())
    assert path.read_text() == broken
    assert any(m.startswith(f"{path}: not saved: the file there is not a scene") for m in messages)


def test_an_edit_that_no_longer_fits_writes_a_new_file(tmp_path):
    """A sphere's `segments`, kept as written, does not fit the pyramid it became: the save
    writes the scene anew (its values right) instead of refusing."""
    from termphong.scene import load_scene, save_scene

    path = tmp_path / "s.toml"
    path.write_text('[[objects]]\nmesh = "sphere"\nsegments = [8, 12]\n')
    scene = load_scene(path)
    scene.objects[0].mesh = "pyramid"
    scene.objects[0].segments = "auto"
    save_scene(scene, path)
    assert load_scene(path) == scene and "segments" not in path.read_text()
