"""The one plugin registry (termphong.util.registry), on a plugin kind of its own: it knows no
kind, so shading models and occlusion methods (test_plugins.py, test_occlusion.py) are two
uses of what is tested here.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from plugin_files import make_distribution
from termphong.util.registry import Registry

GROUP = "tp.widgets"


@dataclass(frozen=True)
class Widget:
    name: str
    order: int = 100
    distribution: str = ""


@dataclass(frozen=True)
class WidgetError:
    name: str
    distribution: str
    error: str

    def __str__(self) -> str:
        return f"widget {self.name!r} ({self.distribution}) failed to load: {self.error}"


class UnknownWidget(LookupError):
    pass


def check(value: str, plugin: object) -> None:
    if not isinstance(plugin, Widget):
        raise TypeError(f"{value} is a {type(plugin).__name__}, not a Widget")


WIDGETS = '''
from test_registry import Widget  # this module: pytest imports the tests by their own names

late = Widget("late", order=5)
early = Widget("early", order=1)
same_order_b = Widget("b", order=3)
same_order_a = Widget("a", order=3)
twin = Widget("early", order=2)
not_a_widget = 42
'''

MODULES = ("tp_widgets", "tp_widgets_exit")


@pytest.fixture
def widgets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Registry]:
    make_distribution(tmp_path, "tp-widgets", "0.1", {
        "late": "tp_widgets:late", "early": "tp_widgets:early", "b": "tp_widgets:same_order_b",
        "a": "tp_widgets:same_order_a", "twin": "tp_widgets:twin",
        "nope": "tp_widgets:not_a_widget", "ghost": "tp_widgets:missing"},
        {"tp_widgets": WIDGETS}, group=GROUP)
    make_distribution(tmp_path, "tp-exits", "0.1", {"exits": "tp_widgets_exit:w"},
                      {"tp_widgets_exit": "import sys\nsys.exit(3)\n"}, group=GROUP)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield Registry(GROUP, check, "widget", WidgetError, UnknownWidget, "widget")
    sys.path[:] = [p for p in sys.path if p != str(tmp_path)]
    for module in MODULES:
        sys.modules.pop(module, None)
    importlib.invalidate_caches()


def test_plugins_load_in_order_and_the_broken_are_reported_by_name(widgets) -> None:
    found, errors = widgets.discover()
    assert list(found) == ["early", "a", "b", "late"]  # (order, name), not entry point order
    assert {p.distribution for p in found.values()} == {"tp-widgets"}
    by_name = {e.name: e for e in errors}
    assert set(by_name) == {"twin", "nope", "ghost", "exits"}
    assert str(by_name["exits"]) == "widget 'exits' (tp-exits) failed to load: SystemExit: 3"
    assert by_name["nope"].error == "TypeError: tp_widgets:not_a_widget is a int, not a Widget"
    assert "AttributeError" in by_name["ghost"].error
    # a second plugin of a name already taken is broken; the first one, in entry point order,
    # keeps it
    assert by_name["twin"].error == "duplicate widget name 'early'"
    assert found["early"].order == 1
    assert widgets.discover() is widgets.discover()  # loaded once


def test_get_names_the_broken_plugin_or_the_closest_known_name(widgets) -> None:
    assert widgets.get("late").name == "late"
    with pytest.raises(UnknownWidget, match=r"^widget 'exits' \(tp-exits\) failed to load"):
        widgets.get("exits")
    with pytest.raises(UnknownWidget) as info:
        widgets.get("lat", also=("none-at-all",))
    assert str(info.value) == ('unknown widget "lat"; did you mean "late"? '
                               '(available: none-at-all, early, a, b, late)')


def test_a_plugin_marked_broken_moves_to_the_errors_once(widgets) -> None:
    error = WidgetError("late", "tp-widgets", "it failed later")
    for _ in range(2):
        assert widgets.mark_broken(error) is error
    found, errors = widgets.discover()
    assert "late" not in found and errors.count(error) == 1
    with pytest.raises(UnknownWidget, match="it failed later"):
        widgets.get("late")
    assert "late" in widgets.discover(refresh=True)[0]  # a refresh loads it again


def test_kept_and_added_undo_what_happened_inside(widgets) -> None:
    before = {k: v for k, v in widgets.discover()[0].items()}
    with widgets.added(Widget("extra", order=2), Widget("a", order=9, distribution="mine")):
        found = widgets.discover()[0]
        assert list(found) == ["early", "extra", "b", "late", "a"]
        assert found["a"].distribution == "mine"
        with widgets.kept():
            widgets.mark_broken(WidgetError("extra", "?", "gone"))
            assert "extra" not in widgets.discover()[0]
        assert "extra" in widgets.discover()[0]
    assert widgets.discover()[0] == before
    assert not any(e.name == "extra" for e in widgets.discover()[1])
