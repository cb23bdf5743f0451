"""`CheckedResolver`: every file a mesh file references (a glTF's buffers and images, an
OBJ's material libraries) is read through it, because a 1 KB file can name `/dev/zero`, a FIFO
or a 40 GB `.bin`, which trimesh's own resolver would read (or wait on forever). What is
checked is exactly what is read (docs/hardening.md lists the rules).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from urllib.parse import unquote, urlparse

from trimesh.resolvers import FilePathResolver

from termphong.mesh.model import MeshError
from termphong.util.files import NotRegularFile, kind_of, read_regular
from termphong.util.limits import override_hint


class CheckedResolver(FilePathResolver):
    """trimesh's resolver for the mesh file at `path`, allowed `most` bytes with the file's
    own `used`. A refusal is a MeshError naming the reference; it is also kept in `refusal`,
    because trimesh swallows every error of an image (and draws without it).

    The rules: a reference is a relative path (`..` allowed: a user's file may keep its
    textures in `../textures/`), resolved against the folder of the file as named; absolute
    paths and URIs with a scheme are refused (base64 `data:` URIs never reach a resolver)
    unless `absolute` (OBJ exporters write absolute MTL paths).
    Only a regular file is opened, without waiting (O_NONBLOCK, in case a FIFO appeared since
    the stat), and the glTF with every file it references stays within `most` bytes; a file
    named twice is read and counted once."""

    def __init__(self, path: Path, used: int, most: int, absolute: bool = False) -> None:
        super().__init__(path)
        self.absolute = absolute
        self.text = path.suffix.lower() == ".gltf"
        self.path = path
        self.folder = Path(os.path.abspath(path)).parent
        self.used = used
        self.most = most
        self.read: dict[str, bytes] = {}
        self.asked: list[str] = []  # every name, in order (gltf.read looks)
        self.missing: list[str] = []  # names of files that are not there
        self.refusal: MeshError | None = None  # the first reference refused for another reason

    def get(self, name: str) -> bytes:
        self.asked.append(name)
        if self.text and self.asked == ["model.gltf"]:
            # trimesh's second guess when the text is not JSON: never another file's mesh
            raise MeshError(self.path, "cannot read mesh: not glTF: invalid JSON")
        if name not in self.read:
            self.read[name] = self._read(name)
        return self.read[name]

    def write(self, name: str, data) -> None:
        raise MeshError(self.path, f"not writing {name}: termphong only reads mesh files")

    def keys(self):  # trimesh's walks the whole folder; no loader here needs a listing
        return iter(())

    def _refuse(self, name: str, why: str) -> MeshError:
        error = MeshError(self.path, f"references {name}, which {why}")
        if self.refusal is None:
            self.refusal = error
        return error

    def _read(self, name: str) -> bytes:
        name = str(name)
        if not self.absolute and (os.path.isabs(name) or name.startswith("\\")
                                  or urlparse(name).scheme):
            raise self._refuse(name, "is not a relative path: a glTF's files are named "
                                     "relative to it (or embedded as base64 data: URIs)")
        file, info = self.folder / name, None
        for candidate in dict.fromkeys((name, unquote(name))):  # URIs may be %-escaped
            try:
                file, info = self.folder / candidate, os.stat(self.folder / candidate)
                break
            except (FileNotFoundError, NotADirectoryError):
                continue
            except (OSError, ValueError) as exc:  # no permission to look, a NUL byte
                raise self._refuse(name, f"cannot be read: {_reason(exc)}") from None
        if info is None:
            self.missing.append(name)
            raise MeshError(self.path, f"references {name}, which is missing")
        if not stat.S_ISREG(info.st_mode):
            raise self._refuse(name, f"is {kind_of(info.st_mode)}, not a regular file")
        self._check_total(name, info.st_size)
        try:
            data = read_regular(file, self.most - self.used)
        except NotRegularFile as exc:  # replaced since the stat
            raise self._refuse(name, f"is {kind_of(exc.mode)}, not a regular file") from None
        except OSError as exc:
            raise self._refuse(name, f"cannot be read: {_reason(exc)}") from None
        self._check_total(name, len(data))  # it grew since the stat
        self.used += len(data)
        return data

    def _check_total(self, name: str, size: int) -> None:
        if self.used + size > self.most:
            raise self._refuse(name, f"is {size} bytes: {self.used + size} bytes with the "
                                     f"file, over the limit of {self.most} "
                                     + override_hint("MAX_MESH_BYTES"))


def _reason(exc: Exception) -> str:
    return (exc.strerror if isinstance(exc, OSError) else None) or str(exc)
