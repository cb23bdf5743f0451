"""The viewer's keys: one table of bindings that Textual binds on the app and the help screen
lists, so the two cannot disagree; the mouse and the view's own keys are listed beside it.
An action named here is a method `action_...` of the app.
"""

from __future__ import annotations

from textual.app import App
from textual.binding import Binding

from termphong.scene.camera import FOV_RANGE
from termphong.shading import ShadingModel
from termphong.util.text import safe_text

ORBIT_STEP = 5.0  # degrees per arrow press

KEYS = [
    Binding("q", "quit", "Quit"),
    Binding("question_mark", "help", "Help", key_display="?"),
    *[Binding(str(i), f"shader({i - 1})", f"Shader {i}", show=False) for i in range(1, 10)],
    Binding("left_square_bracket", "right_shader(-1)", "Right half: previous shader",
            show=False, key_display="["),
    Binding("right_square_bracket", "right_shader(1)", "Right half: next shader",
            show=False, key_display="]"),
    Binding("w,W", "fly(0, 1, 0)", "Move up", show=False),
    Binding("s,S", "fly(0, -1, 0)", "Move down", show=False),
    Binding("a,A", "fly(-1, 0, 0)", "Move left", show=False),
    Binding("d,D", "fly(1, 0, 0)", "Move right", show=False),
    Binding("space", "fly(0, 0, 1)", "Move forward", show=False),
    Binding("x,X,shift+space", "fly(0, 0, -1)", "Move back", show=False),
    Binding("left", f"orbit({-ORBIT_STEP}, 0)", "Orbit left", show=False),
    Binding("right", f"orbit({ORBIT_STEP}, 0)", "Orbit right", show=False),
    Binding("up", f"orbit(0, {ORBIT_STEP})", "Orbit up", show=False),
    Binding("down", f"orbit(0, {-ORBIT_STEP})", "Orbit down", show=False),
    Binding("plus,equals_sign", "zoom(-1)", "Zoom in", show=False, key_display="+"),
    Binding("minus", "zoom(1)", "Zoom out", show=False, key_display="-"),
    Binding("r", "reset_view", "Reset"),
    Binding("p", "pause", "Pause"),
    Binding("c", "compare", "Compare"),
    Binding("e", "export", "Export"),
    Binding("E,shift+e", "turntable", "Export a turntable GIF", show=False, key_display="E"),
    Binding("ctrl+s", "save", "Save"),
    Binding("f2,backslash", "toggle_panel", "Panel"),
    Binding("g", "graphics", "Pixels or half-blocks", show=False),
    Binding("o", "occlusion_method", "Ambient occlusion: next method", show=False),
    Binding("i", "probe", "Probe: pin the numbers behind a pixel (arrows move it), or free it",
            show=False),
    Binding("f", "overlay('wireframe')", "Wireframe: the triangles drawn", show=False),
    Binding("n", "overlay('normals')", "Vertex normals", show=False),
    Binding("b", "cull", "Back-face culling", show=False),
    Binding("l", "light_drag", "Mouse drag moves the panel's light (or ctrl+drag)", show=False),
    Binding("t", "terms", "The equation's terms alone: ambient, diffuse, specular, AO, all",
            show=False),
    Binding("O,shift+o", "occlusion_only", "Ambient occlusion term alone (grey)",
            show=False, key_display="O"),
    Binding("escape", "focus_view", "Focus the view", show=False),
]
EXTRA_HELP = [  # bindings that live on the view, and the mouse
    ("tab", "Next shader (left half in compare mode)"),
    ("mouse drag", "Orbit the target"),
    ("mouse click", "Pin the probe on that pixel"),
    ("ctrl+mouse drag", "Move the panel's light about the target, at its distance"),
    ("mouse wheel", f"Zoom (field of view {FOV_RANGE[0]:g}-{FOV_RANGE[1]:g} degrees)"),
]


def help_rows(app: App, models: list[ShadingModel]) -> list[tuple[str, str]]:
    """(keys, what they do) for every binding, as `app` displays keys; 1 .. 9 in one row
    naming the `models` they pick."""
    rows = []
    for b in KEYS:
        assert isinstance(b, Binding)
        keys = b.key_display or ", ".join(
            app.get_key_display(Binding(k, "")) for k in b.key.split(","))
        if b.action.startswith("shader("):
            if b.key == "1":
                names = safe_text(", ".join(f"{i + 1} {m.name}"
                                            for i, m in enumerate(models[:9])))
                rows.append(("1 .. 9", f"Pick a shader ({names})"))
        else:
            rows.append((keys, b.description))
    return rows + list(EXTRA_HELP)
