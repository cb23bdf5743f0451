"""What several readers share: text decoding, texture coordinates, vertex colours, and glTF's
metallic-roughness material as Phong (glTF files and the generic formats both carry it).
"""

from __future__ import annotations

import math

import numpy as np

from termphong.mesh.model import FileMaterial


def decode(data: bytes) -> str:
    """UTF-8, else Latin-1: OBJ's syntax is ASCII, so only comments and names can differ, and
    Latin-1 maps every byte (trimesh would ask charset_normalizer to guess instead)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def rgb(values, default) -> tuple[float, float, float]:
    """Three values clamped to [0, 1], or `default` when there are not three numbers (NaN
    included: a reader refuses it by name first, this keeps it from reaching a frame)."""
    try:
        out = [min(max(float(x), 0.0), 1.0) for x in list(values)[:3]]
    except (TypeError, ValueError):
        return default
    if any(math.isnan(x) for x in out):
        return default
    return (out[0], out[1], out[2]) if len(out) == 3 else default


def uvs(g, count: int) -> np.ndarray | None:
    """trimesh's per-vertex texture coordinates (OBJ's convention: v = 0 at the image's
    bottom; trimesh turns glTF's around to it), or None."""
    uv = getattr(getattr(g, "visual", None), "uv", None)
    if uv is None:
        return None
    uv = np.asarray(uv, dtype=np.float64)
    return uv if uv.shape == (count, 2) and np.isfinite(uv).all() else None


def vertex_colors(tm) -> np.ndarray | None:
    """A PLY's (or OFF's) per-vertex colours as [0, 1] RGB, used as stored (like texels: see
    docs/scene-format.md), or None when the file has none."""
    visual = getattr(tm, "visual", None)
    if getattr(visual, "kind", None) != "vertex":
        return None
    rgba = np.asarray(visual.vertex_colors)
    if rgba.ndim != 2 or len(rgba) != len(tm.vertices) or rgba.shape[1] < 3:
        return None
    return rgba[:, :3].astype(np.float64) / 255.0


def warn_opacity(material: FileMaterial, key: str, warnings: list[str]) -> None:
    """Every face is drawn opaque: a file that asks for transparency is told so."""
    if material.opacity < 1.0:
        warnings.append(f"material {material.name}: {key} {material.opacity:g} (transparency) "
                        "is not drawn: opaque")


def pbr_material(tm) -> FileMaterial | None:
    """The metallic-roughness material trimesh found for `tm` (a PLY's, an untagged glTF
    part's) as Phong, or None; non-finite factors are clamped like glTF's own (gltf.py)."""
    material = getattr(getattr(tm, "visual", None), "material", None)
    if material is None or not hasattr(material, "baseColorFactor"):
        return None
    base = material.baseColorFactor
    base = np.array([1.0, 1.0, 1.0, 1.0]) if base is None else np.asarray(base, dtype=float)
    if base.max() > 1.0:  # trimesh may hand it over as 8-bit
        base = base / 255.0

    def factor(value) -> float:
        value = float(value if value is not None else 1.0)
        return min(max(value, 0.0), 1.0) if not math.isnan(value) else 1.0

    name = str(getattr(material, "name", "") or "material")
    return pbr_phong(name, np.nan_to_num(base, nan=1.0), factor(material.metallicFactor),
                     factor(material.roughnessFactor))


def pbr_phong(name: str, base, metal: float, rough: float, texture: str = "",
              texture_path: str = "") -> FileMaterial:
    """glTF's metallic-roughness as Phong (docs/scene-format.md states the rule), from values
    already in [0, 1]: kd = base * (1 - metallic), ks = 0.04 * (1 - metallic) + base *
    metallic, ka = 0.2 * kd, exponent = 2 / alpha^2 - 2 with alpha = roughness^2 (1 to 10^4)."""
    base = np.asarray(base, dtype=float)
    kd = base[:3] * (1.0 - metal)
    ks = 0.04 * (1.0 - metal) + base[:3] * metal
    alpha = max(rough, 1e-3) ** 2
    exponent = min(max(2.0 / alpha ** 2 - 2.0, 1.0), 1e4)
    return FileMaterial(name, rgb(0.2 * kd, ()), rgb(kd, ()), rgb(ks, ()), exponent,
                        float(base[3]) if len(base) > 3 else 1.0, texture, texture_path)
