"""The probe: a pixel pinned with `i` or a click, and the numbers behind it in the panel.

The numbers are `renderer.inspection`'s (what `termphong inspect` prints), computed on a worker
thread for the frame the view shows (its size, pixel aspect, time and the shader of the half
under the probe) and formatted for a person: 4 significant digits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from textual.widgets import Static

from termphong.renderer.inspection import person
from termphong.renderer.terms import TERMS
from termphong.util.text import safe_text

NONE = "No probe: i pins one at the centre, a click where it is; arrows move it, i frees it."


def _triple(values: list[float]) -> str:
    return "(" + ", ".join(person(v) for v in values) + ")"


def describe(report: dict[str, Any]) -> str:
    """The panel's text for an inspection report (renderer.inspection.inspect_pixel)."""
    x, y = report["pixel"]
    lines = [f"pixel {x},{y} · {report['shader']} ({report['stage']})"]
    if report["object"] is None:
        lines.append("background")
    else:
        lines.append(f"{report['object']}, triangle {report['face']}")
    if "lights" in report:
        if "centroid" in report:
            lines.append("lit once, at the face's centroid:")
        lines += [f"P {_triple(report['position'])}", f"N {_triple(report['normal'])}",
                  f"V {_triple(report['view'])}"]
        for i, light in enumerate(report["lights"], 1):
            lines += [f"light {i}: L {_triple(light['L'])}",
                      f" R {_triple(light['R'])}", f" H {_triple(light['H'])}",
                      f" N.L {person(light['n_dot_l'])}  R.V {person(light['r_dot_v'])}"
                      f"  N.H {person(light['n_dot_h'])}"]
            lines += [f" {term} {_triple(light[term])}" for term in TERMS]
        lines += [f"sum {term} {_triple(report[term])}" for term in TERMS]
        lines.append(f"occlusion {person(report['occlusion'])}")
        reflected = "H" if report["shader"] == "blinn" else "R"
        lines.append(f"N pink · L light · {reflected} yellow · V cyan")  # the arrows
        for i, (w, v) in enumerate(zip(report.get("weights", ()), report.get("vertices", ()),
                                       strict=True)):
            lines.append(f"vertex {i + 1} × {person(w)}: {_triple(v['colour'])}")
    r, g, b = report["display"]
    lines += [f"linear {_triple(report['linear'])}",
              f"shown #{r:02x}{g:02x}{b:02x} ({r}, {g}, {b})"]
    return "\n".join(lines)


@dataclass(frozen=True)
class Pinned:
    """Where the probe is: a pixel of the view's frame (x from the left, y from the top)."""

    x: int
    y: int

    def moved(self, dx: int, dy: int, size: tuple[int, int]) -> Pinned:
        w, h = size
        return Pinned(min(max(self.x + dx, 0), w - 1), min(max(self.y + dy, 0), h - 1))


class ProbeReport(Static):
    """The panel's Probe section: the numbers, or how to pin a probe."""

    def __init__(self, id: str | None = "probe-report") -> None:
        super().__init__(NONE, markup=False, id=id)  # names from files show as written

    def show(self, report: dict[str, Any] | None) -> None:
        text = NONE if report is None else describe(report)
        self.update("\n".join(safe_text(line) for line in text.split("\n")))


def inspect_state(state: Any, time: float, pinned: Pinned) -> dict[str, Any]:
    """The report of the pinned pixel of the frame `state` (a view.ViewState) drew at `time`:
    the half under it in compare mode, at the view's own pixel aspect."""
    from termphong.renderer.inspection import inspect_pixel

    composition = state.composition
    _, model, width, x = composition.part_at(pinned.x)
    report = inspect_pixel(composition.scene, max(width, 1), composition.pixels[1],
                           min(x, width - 1), pinned.y, model, time,
                           pixel_aspect=composition.pixel_aspect)
    report["pixel"] = [pinned.x, pinned.y]  # the view's pixel, across both halves
    return report
