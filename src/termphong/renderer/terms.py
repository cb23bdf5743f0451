"""One term of the lighting equation alone: I = I_a K_a + sum_i [K_d (N.L_i) I_i + K_s f I_i].

A term is drawn by the model's own `illuminate` with the rest of the equation zeroed: the
material's other coefficients (the pipeline already splits a textured material this way) and,
for one light, the other lights' colours. So every installed model, a plugin's too, shows its
terms at its own stage (flat per face, Gouraud per vertex, Phong per pixel), and for a model
linear in its coefficients (the built-ins) the three term frames add up to the full frame.
Lamps and the background are black: they belong to no term.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from termphong.renderer.frame import DrawItem, FrameSetup

TERMS = ("ambient", "diffuse", "specular")
# Where each term's coefficients sit in the material (10,) and the light (12,) rows
MATERIAL = {"ambient": slice(0, 3), "diffuse": slice(3, 6), "specular": slice(6, 9)}
_LIGHT = {"ambient": slice(3, 6), "diffuse": slice(6, 9), "specular": slice(9, 12)}
BLACK = (0.0, 0.0, 0.0)


def check(term: str | None, light: int | None, lights: int) -> None:
    """ValueError with a one-line message for a term or light index that does not exist."""
    if term is not None and term not in TERMS:
        raise ValueError(f"unknown term {term!r}; expected one of {', '.join(TERMS)}")
    if light is not None and not 0 <= light < lights:
        raise ValueError(f"light {light}: the scene has lights 0..{lights - 1}" if lights
                         else f"light {light}: the scene has no lights")


def _item(item: DrawItem, term: str | None) -> DrawItem:
    if item.unlit is not None:  # a lamp: in no term
        return replace(item, unlit=BLACK)
    if term is None:
        return item
    return replace(item, material=term_material(item.material, term))


def term_material(material: np.ndarray, term: str) -> np.ndarray:
    """`material` with every coefficient but `term`'s zeroed (the exponent kept: it shapes
    the specular term)."""
    out = np.zeros_like(material)
    out[MATERIAL[term]] = material[MATERIAL[term]]
    out[9] = material[9]
    return out


def only(setup: FrameSetup, term: str | None = None, light: int | None = None) -> FrameSetup:
    """`setup` drawing only `term` ("ambient", "diffuse", "specular"; None: all three) of
    only `light` (an index; None: every light), lamps and background black."""
    check(term, light, len(setup.lights))
    lights = setup.lights.copy()
    if light is not None:
        others = np.arange(len(lights)) != light
        for part in _LIGHT.values():
            lights[others, part] = 0.0
    items = [_item(item, term) for item in setup.items]
    return replace(setup, items=items, lights=lights, background=np.zeros(3))
