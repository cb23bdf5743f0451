"""glTF and GLB: every mesh of the file's scene, placed by its node transform, with its own
material. The files it references are read through `CheckedResolver` (resolver.py). Its
images are not trimesh's business: they are taken out of the file trimesh is given and handed
to `textures` as bytes, one entry per image however many materials use it, so that an image
that cannot be decoded is a warning (as through OBJ) and a shared 4096x4096 PNG is decoded once.
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
import io
import json
import math
import struct
from pathlib import Path

import numpy as np
import trimesh

from termphong.mesh.formats.common import pbr_material, pbr_phong, uvs, warn_opacity
from termphong.mesh.formats.resolver import CheckedResolver
from termphong.mesh.model import FileMaterial, MeshError, RawMesh

__all__ = ["CheckedResolver", "read"]

_TAG = "\0termphong-material-"  # the name trimesh is given for material i: "_TAG{i}"


def read(path: Path, data: bytes, max_bytes: int) -> RawMesh:
    """The glTF or GLB `data` of the file at `path`, its references and it within `max_bytes`.
    A missing buffer is an error, a missing or undecodable image a warning (drawn without it).
    trimesh's force="mesh" would merge the meshes into one material, so the scene is dumped
    instead; the dump drops the file's vertex normals, so a glTF is drawn with computed ones."""
    resolver = CheckedResolver(path, len(data), max_bytes)
    glb = path.suffix.lower() == ".glb"
    header, binary = _split_glb(path, data) if glb else (_json(path, data), None)
    _check_nodes(path, header)
    given = {k: v for k, v in header.items() if k not in ("images", "textures")}
    if isinstance(header.get("materials"), list):
        given["materials"] = [dict(m, name=f"{_TAG}{i}") if isinstance(m, dict) else m
                              for i, m in enumerate(header["materials"])]
    text = json.dumps(given).encode()
    try:
        with np.errstate(all="ignore"):  # a NaN matrix: build() names the NaN vertices
            loaded = trimesh.load(io.BytesIO(_join_glb(text, binary) if glb else text),
                                  file_type="glb" if glb else "gltf", process=False,
                                  resolver=resolver)
    except Exception:
        if resolver.refusal is not None:  # trimesh may have wrapped it
            raise resolver.refusal from None
        raise
    if resolver.refusal is not None:
        raise resolver.refusal
    images = _Images(path, header, binary, resolver)  # every one read (checked) now
    warnings: list[str] = []
    parts = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    parts = [g for g in parts if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not parts:
        raise MeshError(path, "the mesh has no faces")
    positions, faces, face_material, materials = [], [], [], []
    coords: list[np.ndarray] | None = []
    offset = 0
    for g in parts:
        uv = uvs(g, len(g.vertices))
        if coords is not None and uv is not None:
            coords.append(uv)
        else:
            coords = None
        positions.append(np.asarray(g.vertices, dtype=np.float64))
        faces.append(np.asarray(g.faces, dtype=np.int64) + offset)
        offset += len(g.vertices)
        material = _material(path, header, g, images)
        index = -1
        if material is not None:
            warn_opacity(material, "baseColorFactor alpha", warnings)
            materials.append(material)
            index = len(materials) - 1
        face_material.append(np.full(len(g.faces), index))
    warnings[:0] = [f"image {name} not found: drawn without it" for name in resolver.missing]
    return RawMesh(np.concatenate(positions), np.concatenate(faces), None,
                   np.concatenate(face_material) if materials else None, materials, warnings,
                   np.concatenate(coords) if coords else None)


def _json(path: Path, data: bytes) -> dict:
    """The glTF's JSON (decoded as trimesh would), or a MeshError saying why it is not."""
    from trimesh.util import decode_text

    try:
        header = json.loads(decode_text(data))
    except Exception as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MeshError(path, f"cannot read mesh: not glTF: invalid JSON: {first}") from None
    if not isinstance(header, dict):
        raise MeshError(path, "cannot read mesh: not glTF: the JSON is not an object")
    return header


def _split_glb(path: Path, data: bytes) -> tuple[dict, bytes | None]:
    """A GLB's JSON and its BIN chunk (None if it has none)."""
    if len(data) < 20 or data[:4] != b"glTF":
        raise MeshError(path, "cannot read mesh: not a GLB file (no glTF header)")
    size, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON" or 20 + size > len(data):
        raise MeshError(path, "cannot read mesh: not a GLB file (no JSON chunk)")
    header = _json(path, data[20:20 + size])
    rest = 20 + size + (-size % 4)
    binary = None
    if rest + 8 <= len(data):
        length, kind = struct.unpack_from("<I4s", data, rest)
        if kind == b"BIN\0":
            binary = data[rest + 8:rest + 8 + length]
    return header, binary


def _join_glb(text: bytes, binary: bytes | None) -> bytes:
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<I4s", len(text), b"JSON") + text
    if binary is not None:
        binary += b"\0" * (-len(binary) % 4)
        chunks += struct.pack("<I4s", len(binary), b"BIN\0") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def _check_nodes(path: Path, header: dict) -> None:
    """A node transform holding NaN or an infinity is refused by its key (trimesh would make
    NaN vertices of it, with numpy's warnings)."""
    nodes = header.get("nodes")
    for i, node in enumerate(nodes if isinstance(nodes, list) else []):
        for key in ("matrix", "translation", "rotation", "scale"):
            values = node.get(key) if isinstance(node, dict) else None
            if isinstance(values, list) and not all(
                    isinstance(v, int | float) and math.isfinite(v) for v in values):
                raise MeshError(path, f"nodes[{i}].{key}: NaN, infinite or not a number")


def _material(path: Path, header: dict, g, images: _Images) -> FileMaterial | None:
    """The FileMaterial of the glTF material trimesh gave part `g` (found by the name it was
    given), from the file's own numbers; a part trimesh made a material for goes by it."""
    material = getattr(getattr(g, "visual", None), "material", None)
    name = str(getattr(material, "name", "") or "")
    if not name.startswith(_TAG):
        return pbr_material(g)
    index = int(name[len(_TAG):])
    entry = header["materials"][index]
    shown = str(entry.get("name") or "material")
    where = f"materials[{index}].pbrMetallicRoughness"
    pbr = entry.get("pbrMetallicRoughness")
    if not isinstance(pbr, dict):  # an extension's material (specular-glossiness): trimesh's
        made = pbr_material(g)
        return None if made is None else dataclasses.replace(made, name=shown)
    base = _numbers(path, pbr, "baseColorFactor", where, [1.0, 1.0, 1.0, 1.0])
    base = np.round(np.clip(base + [1.0] * (4 - len(base)), 0.0, 1.0)[:4] * 255.0) / 255.0
    metal = _numbers(path, pbr, "metallicFactor", where, [1.0])[0]
    rough = _numbers(path, pbr, "roughnessFactor", where, [1.0])[0]
    texture = texture_path = ""
    found = images.of(pbr.get("baseColorTexture"))
    if found is not None:
        texture, texture_path = found
    return pbr_phong(shown, base, metal, rough, texture, texture_path)


def _numbers(path: Path, table: dict, key: str, where: str, default: list[float]) -> list:
    """The number (or list of numbers) at `key`, clamped to glTF's [0, 1]; NaN is refused by
    its key path, anything not a number is taken as the default."""
    value = table.get(key, default)
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, int | float) and not isinstance(v, bool)
                             for v in values):
        return default
    if any(math.isnan(v) for v in values):
        raise MeshError(path, f"{where}.{key}: NaN where a number belongs")
    return [min(max(float(v), 0.0), 1.0) for v in values]


class _Images:
    """A glTF's images as bytes for `textures`, each fetched once: a data: URI decoded, a file
    read through the resolver, a buffer view cut from its buffer."""

    def __init__(self, path: Path, header: dict, binary: bytes | None,
                 resolver: CheckedResolver) -> None:
        self.path, self.header, self.binary, self.resolver = path, header, binary, resolver
        listed = header.get("images")
        self.kept = {i: self._keep(i, image) if isinstance(image, dict) else None
                     for i, image in enumerate(listed if isinstance(listed, list) else [])}

    def of(self, ref) -> tuple[str, str] | None:
        """(name shown, texture path) of a baseColorTexture reference, or None."""
        try:
            source = self.header["textures"][ref["index"]]["source"]
        except (KeyError, IndexError, TypeError):
            return None
        return self.kept.get(source) if isinstance(source, int) else None

    def _keep(self, index: int, image: dict) -> tuple[str, str] | None:
        from termphong.mesh import textures

        uri = image.get("uri")
        shown = "baseColorTexture"
        try:
            if isinstance(uri, str) and uri.startswith("data:"):
                blob = base64.b64decode(uri.partition(",")[2])
            elif isinstance(uri, str):
                shown = uri
                blob = self.resolver.get(uri)
            else:
                blob = self._view(image["bufferView"])
        except MeshError:
            if self.resolver.refusal is not None:
                raise self.resolver.refusal from None
            return None  # missing: warned by name
        except (KeyError, IndexError, TypeError, ValueError, binascii.Error):
            blob = b""  # a broken reference: the texture's warning says it is empty
        key = f"{self.path}#{index}"
        textures.keep_embedded(key, blob)
        return shown, key

    def _view(self, index) -> bytes:
        view = self.header["bufferViews"][index]
        buffer = self.header["buffers"][view["buffer"]]
        uri = buffer.get("uri")
        if uri is None:
            data = self.binary or b""
        elif uri.startswith("data:"):
            data = base64.b64decode(uri.partition(",")[2])
        else:
            data = self.resolver.get(uri)
        start = int(view.get("byteOffset", 0))
        return data[start:start + int(view["byteLength"])]
