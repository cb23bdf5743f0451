"""The material table equals docs/original-demo.md entry for entry, and mix is exact."""

from __future__ import annotations

import re

from hypothesis import given
from hypothesis import strategies as st

from conftest import DOCS
from termphong.scene.materials import PRESETS, Material, mix


def demo_table() -> dict[str, tuple]:
    rows = {}
    for line in (DOCS / "original-demo.md").read_text().splitlines():
        m = re.match(r"\|\s*([a-z_]+)\s*\|([^|]+)\|([^|]+)\|([^|]+)\|([^|]+)\|\s*$", line)
        if m and m.group(1) != "name" and re.match(r"\s*[.\d]", m.group(2)):
            def nums(s):
                return tuple(float(x) for x in s.split())
            rows[m.group(1)] = (nums(m.group(2)), nums(m.group(3)), nums(m.group(4)),
                                float(m.group(5)))
    return rows


def test_table_matches_the_original_digit_for_digit():
    table = demo_table()
    assert len(table) == 24
    assert list(PRESETS) == list(table)
    for name, (a, d, s, shininess) in table.items():
        m = PRESETS[name]
        assert (m.ambient, m.diffuse, m.specular, m.shininess) == (a, d, s, shininess), name


def test_emerald_jade_mix_is_the_plain_blend():
    m = mix(PRESETS["emerald"], PRESETS["jade"], 0.5)
    e, j = PRESETS["emerald"], PRESETS["jade"]
    assert m.diffuse == tuple(a * 0.5 + b * 0.5 for a, b in zip(e.diffuse, j.diffuse,
                                                                  strict=True))
    assert m.shininess == e.shininess * 0.5 + j.shininess * 0.5


unit = st.floats(0.0, 1.0)
colour = st.tuples(unit, unit, unit)
materials = st.builds(Material, colour, colour, colour, unit)


@given(materials, materials, unit)
def test_mix_is_exact_for_any_t(a, b, t):
    m = mix(a, b, t)
    for field in ("ambient", "diffuse", "specular"):
        expect = tuple(x * t + y * (1.0 - t) for x, y in zip(getattr(a, field),
                                                              getattr(b, field), strict=True))
        assert getattr(m, field) == expect
    assert m.shininess == a.shininess * t + b.shininess * (1.0 - t)
    assert mix(a, b, 1.0) == a and mix(a, b, 0.0) == b


def test_material_array_layout():
    arr = PRESETS["gold"].as_array(512.0)
    assert arr.shape == (10,) and arr[9] == 0.4 * 512.0
    assert tuple(arr[3:6]) == PRESETS["gold"].diffuse
