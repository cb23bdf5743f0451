"""Saving scenes, atomically. A new file gets only the keys that differ from their defaults;
saving over a scene file edits that file in place, so what its author wrote stays.

The edit starts from the file as it is on disk now, and changes only the values in which the
scene differs from what that text loads as: comments, key order, blank lines and number
spellings stay, a key left at its value stays as written (present or absent). The text is
validated before anything is written, so load_scene(path) == scene after every save.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from difflib import SequenceMatcher
from pathlib import Path
from typing import Any

from tomlkit.exceptions import TOMLKitError
from tomlkit.items import InlineTable

from termphong.scene.load import _read_scene_bytes, parse_text
from termphong.scene.model import MaterialSpec, Scene, SceneError
from termphong.scene.schema import SCENE, Context, _Section, dump_table
from termphong.scene.toml_edit import Block, TomlFile, remove_key, set_element, set_value
from termphong.scene.toml_out import toml_document
from termphong.util.files import atomic_write

_ABSENT = object()
_EDIT_FAILURES = (TypeError, ValueError, AttributeError, KeyError, IndexError, StopIteration,
                  AssertionError, TOMLKitError)
_ALIGN_MOST = 4096  # pairs of tables compared to match a changed run of tables; beyond: in order


def scene_to_toml(scene: Scene, base: Path) -> str:
    """The scene as a new TOML text, mesh paths relative to `base`; only non-default keys."""
    return toml_document(dump_table(scene, SCENE, Context(base)))


def edit_toml(text: str, scene: Scene, base: Path, shown: str = "<text>") -> str:
    """`text`, a scene file in `base`, edited so that it loads as `scene`; only what differs
    from what it loads as now is rewritten. SceneError if `text` is not a valid scene."""
    ctx = Context(base)
    old = parse_text(text, shown, base)
    toml = TomlFile(text)
    _edit_table(toml.top, old, scene, SCENE, ctx)
    for key, spec in SCENE.keys.items():
        if spec.section is None:
            continue
        if isinstance(getattr(scene, key), list):
            _edit_array(toml, key, getattr(old, key), getattr(scene, key), spec.section, ctx)
        else:
            _edit_section(toml, key, getattr(old, key), getattr(scene, key), spec.section, ctx)
    return toml.text()


def _dump_key(obj: Any, key: str, section: _Section, dumped: dict[str, Any],
              ctx: Context) -> Any:
    """The value to write for `key`, its default included; None for an empty extra key."""
    if key in dumped:
        return dumped[key]
    spec = section.keys[key]
    return None if spec.read is not None else spec.dump(getattr(obj, key), ctx)


def _as_written(old: Any, value: Any) -> Any:
    """A mixed material's `t` left out where the file leaves it out and it keeps its default."""
    if isinstance(old, dict) and isinstance(value, dict) and "mix" in value and "t" not in old \
            and value.get("t") == MaterialSpec.t:
        return {k: v for k, v in value.items() if k != "t"}
    return value


def _edit_table(table: Any, old: Any, new: Any, section: _Section, ctx: Context,
                place: Callable[[dict[str, Any]], None] | None = None) -> None:
    """Rewrite the keys of `table` (which loads as `old`) in which `new` differs. An inline
    table is written whole through `place`, its unchanged members as they were."""
    was, now = dump_table(old, section, ctx), dump_table(new, section, ctx)
    changed: dict[str, Any] = {}
    for key, spec in section.keys.items():
        if spec.section is None and was.get(key, _ABSENT) != now.get(key, _ABSENT):
            changed[key] = _as_written(table.get(key), _dump_key(new, key, section, now, ctx))
    if isinstance(table, InlineTable):
        assert place is not None
        place({k: v for k, v in {**table.unwrap(), **changed}.items() if v is not None})
        return
    for key, value in changed.items():
        if value is not None:
            set_value(table, key, value)
        elif key in table:
            remove_key(table, key)


def _edit_section(toml: TomlFile, key: str, old: Any, new: Any, section: _Section,
                  ctx: Context) -> None:
    if dump_table(old, section, ctx) == dump_table(new, section, ctx):
        return
    table = toml.table(key)
    if table is None:
        toml.add_table(key, dump_table(new, section, ctx), list(SCENE.keys))
    else:
        _edit_table(table, old, new, section, ctx,
                    lambda plain: set_value(toml.top, key, plain))


def _edit_array(toml: TomlFile, key: str, old: list[Any], new: list[Any], section: _Section,
                ctx: Context) -> None:
    was = [dump_table(item, section, ctx) for item in old]
    now = [dump_table(item, section, ctx) for item in new]
    if was == now:
        return
    order = list(SCENE.keys)
    elements = toml.elements(key)
    if elements is None or len(elements) != len(old):  # absent: the default ([Light()])
        elements, was = [], []
    after: Block | Any | None = None
    for i, j in _align(was, now, section):
        if j is None:
            toml.remove(elements[i], key)
        elif i is None:
            after = toml.insert(key, now[j], after, order)
        else:
            element = after = elements[i]
            if was[i] == now[j]:
                continue
            if isinstance(element, Block):
                _edit_table(element.table, old[i], new[j], section, ctx)
            else:  # an inline table, which an edit may replace by a new one
                array = toml.top[key]
                at = next(n for n, item in enumerate(array) if item is element)
                _edit_table(element, old[i], new[j], section, ctx,
                            functools.partial(set_element, array, at))
                after = array[at]
    if not new and SCENE.keys[key].always:
        set_value(toml.top, key, [])  # written even when empty: `lights = []`


def _align(was: list[dict[str, Any]], now: list[dict[str, Any]],
           section: _Section) -> list[tuple[int | None, int | None]]:
    """Pairs (old index, new index) in order; None on one side: a table removed or added.
    Equal tables pair first; in a changed run, tables pair by how many keys they share."""
    matcher = SequenceMatcher(None, [repr(d) for d in was], [repr(d) for d in now],
                              autojunk=False)
    out: list[tuple[int | None, int | None]] = []
    for tag, i1, i2, j1, j2 in matcher.get_opcodes():
        if tag == "equal":
            out += zip(range(i1, i2), range(j1, j2), strict=True)
        else:
            out += _pair_run(was, now, range(i1, i2), range(j1, j2), section)
    return out


def _pair_run(was: list[dict[str, Any]], now: list[dict[str, Any]], olds: range, news: range,
              section: _Section) -> list[tuple[int | None, int | None]]:
    """A changed run matched by dynamic programming: the order kept, the shared keys most.
    Two tables pair if they share their name, differ in one key, or share more keys (of those
    either writes) than they differ in: the viewer edits a table, removes or adds one."""
    keys = list(section.keys)

    def score(i: int, j: int) -> int:
        a, b = was[i], now[j]
        written = [k for k in keys if k in a or k in b]
        differ = sum(a.get(k, _ABSENT) != b.get(k, _ABSENT) for k in written)
        named = "name" in a and a.get("name") == b.get("name")
        if named or differ <= 1 or len(written) - differ > differ:
            return 1 + sum(a.get(k, _ABSENT) == b.get(k, _ABSENT) for k in keys)
        return 0

    m, n = len(olds), len(news)
    if m * n > _ALIGN_MOST:
        pairs: list[tuple[int | None, int | None]] = list(zip(olds, news, strict=False))
        pairs += [(i, None) for i in olds[n:]] + [(None, j) for j in news[m:]]
        return pairs
    best = [[0] * (n + 1) for _ in range(m + 1)]
    for a in range(m - 1, -1, -1):
        for b in range(n - 1, -1, -1):
            s = score(olds[a], news[b])
            best[a][b] = max(best[a + 1][b], best[a][b + 1],
                             best[a + 1][b + 1] + s if s else 0)
    out: list[tuple[int | None, int | None]] = []
    a = b = 0
    while a < m or b < n:
        s = score(olds[a], news[b]) if a < m and b < n else 0
        if s and best[a][b] == best[a + 1][b + 1] + s:
            out.append((olds[a], news[b]))
            a, b = a + 1, b + 1
        elif b >= n or (a < m and best[a][b] == best[a + 1][b]):
            out.append((olds[a], None))
            a += 1
        else:
            out.append((None, news[b]))
            b += 1
    return out


def save_scene(scene: Scene, path: str | Path) -> None:
    """Write the scene as TOML, atomically (temporary file, then rename). Over a scene file it
    edits that file (the module's docstring says how); over any other file it refuses.
    `scene` is unchanged."""
    p = Path(path).expanduser()
    shown = str(path)
    parent = p.resolve().parent
    if not parent.is_dir():
        raise SceneError(f"{shown}: cannot save: no such directory {parent}")
    if p.is_dir():
        raise SceneError(f"{shown}: cannot save: is a directory")
    base = _base_text(p, shown)
    text = _edited(base, scene, parent, shown) if base is not None else None
    if text is not None and not _loads_as(text, scene, shown, parent):
        text = None  # an edit that missed: a new file rather than another scene
    if text is None:
        try:
            text = scene_to_toml(scene, parent)
        except (TypeError, ValueError, AttributeError, KeyError) as e:
            raise SceneError(f"{shown}: cannot save: the scene is not valid: {e}") from None
        _loaded(text, shown, parent)
    _write_atomic(p, text.encode("utf-8"), shown)


def _edited(base: str, scene: Scene, parent: Path, shown: str) -> str | None:
    """`base` edited to load as `scene`; None if the edit cannot write it (an invalid scene,
    which the new file's check then names, or a defect of the edit)."""
    try:
        return edit_toml(base, scene, parent, shown)
    except SceneError as e:
        raise _refused(shown, str(e).removeprefix(f"{shown}: ")) from None
    except _EDIT_FAILURES:
        return None


def _loads_as(text: str, scene: Scene, shown: str, parent: Path) -> bool:
    """Whether the edited text reads back as `scene`. A key the edit kept as the user wrote
    it may no longer fit (`segments` once a sphere became a pyramid): then it does not."""
    try:
        return _loaded(text, shown, parent) == scene
    except SceneError:
        return False


def _loaded(text: str, shown: str, parent: Path) -> Scene:
    try:
        return parse_text(text, shown, parent)
    except SceneError as e:
        raise SceneError(f"cannot save, the scene is not valid: {e}") from None


def _base_text(p: Path, shown: str) -> str | None:
    """The text of the file at `p` as it is now, the base of the edit; None if there is no
    regular file there (a device or FIFO the write then refuses)."""
    if not p.is_file():
        return None
    try:
        return _read_scene_bytes(p, shown).decode("utf-8")
    except SceneError as e:
        raise _refused(shown, str(e).removeprefix(f"{shown}: ")) from None
    except UnicodeDecodeError:
        raise _refused(shown, "it is not UTF-8 text") from None


def _refused(shown: str, reason: str) -> SceneError:
    return SceneError(f"{shown}: not saved: the file there is not a scene termphong loads, so "
                      f"it is left as it is (fix it or remove it, then save again): {reason}")


def _write_atomic(p: Path, data: bytes, shown: str) -> None:
    try:
        atomic_write(p, lambda f: f.write(data))
    except OSError as e:
        raise SceneError(f"{shown}: cannot save: {e.strerror or e}") from None
