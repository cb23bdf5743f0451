"""The files a glTF (or GLB) references: external buffers and images, read through a checked
trimesh resolver.

A 1 KB `.gltf` can name `"uri": "/dev/zero"`, a FIFO or a 40 GB `.bin`; trimesh's own
FilePathResolver would open and read whatever the name leads to, hanging or exhausting memory.
`CheckedResolver` is handed to trimesh instead: every file trimesh asks for passes through
`get`, so what is checked is exactly what is read.

The rules (docs/hardening.md lists them):
- A reference is a relative path, resolved against the folder of the glTF as named (a link's
  folder, like an OBJ's mtllib). `..` is allowed: a user's own file may keep its textures in
  `../textures/`. Absolute paths and URIs with a scheme (`/dev/zero`, `file:`, `http:`,
  `C:\\...`) are refused: glTF allows only relative references and `data:` URIs, and a
  downloaded file has no business naming a path on this machine. base64 `data:` URIs never
  reach the resolver (trimesh decodes them; they are part of the file, already measured).
- Only a regular file is opened (links followed): a directory, device, FIFO or socket is
  refused from its stat, never opened; the open itself does not wait (O_NONBLOCK), in case a
  FIFO was put there after the stat.
- The glTF and every file it references together stay within MAX_MESH_BYTES; a file named
  twice is read and counted once.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from urllib.parse import unquote, urlparse

from trimesh.resolvers import FilePathResolver

from termphong.mesh.meshes import MeshError
from termphong.util.files import kind_of
from termphong.util.limits import override_hint


class CheckedResolver(FilePathResolver):
    """trimesh's resolver for the glTF at `path`, allowed `most` bytes with the glTF's own
    `used`. A refusal is a MeshError naming the reference; it is also kept in `refusal`,
    because trimesh swallows every error of an image (and draws without it)."""

    def __init__(self, path: Path, used: int, most: int) -> None:
        super().__init__(path)
        self.text = path.suffix.lower() == ".gltf"
        self.path = path
        self.folder = Path(os.path.abspath(path)).parent
        self.used = used
        self.most = most
        self.read: dict[str, bytes] = {}
        self.asked: list[str] = []  # every name, in order (see meshes._load_gltf)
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
        if os.path.isabs(name) or name.startswith("\\") or urlparse(name).scheme:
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
            fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
            with os.fdopen(fd, "rb") as f:
                mode = os.fstat(f.fileno()).st_mode
                if not stat.S_ISREG(mode):  # replaced since the stat
                    raise self._refuse(name, f"is {kind_of(mode)}, not a regular file")
                data = f.read(self.most - self.used + 1)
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
