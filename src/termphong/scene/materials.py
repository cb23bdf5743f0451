"""The material table: devernay's OpenGL/VRML presets, as the original demo used them.

This module is the one source of truth for presets: the scene loader, the side panel,
`termphong materials`, the docs and the tests all read `PRESETS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Material:
    """Phong material. `shininess` is a fraction; the exponent is shininess * scale."""

    ambient: RGB
    diffuse: RGB
    specular: RGB
    shininess: float

    def as_array(self, shininess_scale: float) -> np.ndarray:
        """Pack as the plugin contract's float64 [ka, kd, ks, exponent] (10 values)."""
        return np.array(
            [*self.ambient, *self.diffuse, *self.specular, self.shininess * shininess_scale],
            dtype=np.float64,
        )


def _m(a: RGB, d: RGB, s: RGB, shininess: float) -> Material:
    return Material(a, d, s, shininess)


PRESETS: dict[str, Material] = {
    "emerald": _m((.0215, .1745, .0215), (.07568, .61424, .07568), (.633, .727811, .633), .6),
    "jade": _m((.135, .2225, .1575), (.54, .89, .63), (.316228, .316228, .316228), .1),
    "obsidian": _m((.05375, .05, .06625), (.18275, .17, .22525),
                   (.332741, .328634, .346435), .3),
    "pearl": _m((.25, .20725, .20725), (1, .829, .829), (.296648, .296648, .296648), .088),
    "ruby": _m((.1745, .01175, .01175), (.61424, .04136, .04136),
               (.727811, .626959, .626959), .6),
    "turquoise": _m((.1, .18725, .1745), (.396, .74151, .69102), (.297254, .30829, .306678), .1),
    "brass": _m((.329412, .223529, .027451), (.780392, .568627, .113725),
                (.992157, .941176, .807843), .21794872),
    "bronze": _m((.2125, .1275, .054), (.714, .4284, .18144), (.393548, .271906, .166721), .2),
    "chrome": _m((.25, .25, .25), (.4, .4, .4), (.774597, .774597, .774597), .6),
    "copper": _m((.19125, .0735, .0225), (.7038, .27048, .0828), (.256777, .137622, .086014), .1),
    "gold": _m((.24725, .1995, .0745), (.75164, .60648, .22648), (.628281, .555802, .366065), .4),
    "silver": _m((.19225, .19225, .19225), (.50754, .50754, .50754),
                 (.508273, .508273, .508273), .4),
    "black_plastic": _m((0, 0, 0), (.01, .01, .01), (.5, .5, .5), .25),
    "cyan_plastic": _m((0, .1, .06), (0, .50980392, .50980392),
                       (.50196078, .50196078, .50196078), .25),
    "green_plastic": _m((0, 0, 0), (.1, .35, .1), (.45, .55, .45), .25),
    "red_plastic": _m((0, 0, 0), (.5, 0, 0), (.7, .6, .6), .25),
    "white_plastic": _m((0, 0, 0), (.55, .55, .55), (.7, .7, .7), .25),
    "yellow_plastic": _m((0, 0, 0), (.5, .5, 0), (.6, .6, .5), .25),
    "black_rubber": _m((.02, .02, .02), (.01, .01, .01), (.4, .4, .4), .078125),
    "cyan_rubber": _m((0, .05, .05), (.4, .5, .5), (.04, .7, .7), .078125),
    "green_rubber": _m((0, .05, 0), (.4, .5, .4), (.04, .7, .04), .078125),
    "red_rubber": _m((.05, 0, 0), (.5, .4, .4), (.7, .04, .04), .078125),
    "white_rubber": _m((.05, .05, .05), (.5, .5, .5), (.7, .7, .7), .078125),
    "yellow_rubber": _m((.05, .05, 0), (.5, .5, .4), (.7, .7, .04), .078125),
}


def mix(a: Material, b: Material, t: float = 0.5) -> Material:
    """The original demo's blend: a*t + b*(1-t) for every field, shininess included."""

    def blend(x: RGB, y: RGB) -> RGB:
        return tuple(xi * t + yi * (1.0 - t) for xi, yi in zip(x, y, strict=True))  # type: ignore[return-value]

    return Material(
        blend(a.ambient, b.ambient),
        blend(a.diffuse, b.diffuse),
        blend(a.specular, b.specular),
        a.shininess * t + b.shininess * (1.0 - t),
    )
