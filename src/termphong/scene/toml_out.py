"""How termphong spells the TOML it writes: floats by repr (the fewest digits that read back
as the same float), so a save/load round trip is exact.

A new scene file is written here whole (`toml_document`); saving over an existing file edits
it through tomlkit (`toml_edit`), and every value that edit writes is spelled here too.
"""

from __future__ import annotations

import datetime
import json
import math
import re
from typing import Any

HEADER = "# termphong scene (the format: termphong's docs/scene-format.md)"


def _toml_string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_value(value: Any, lenient: bool = False) -> str:
    """One TOML value. `lenient` renders anything (for error messages) instead of raising."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v, lenient) for v in value) + "]"
    if isinstance(value, dict):
        body = ", ".join(f"{toml_key(k)} = {toml_value(v, lenient)}" for k, v in value.items())
        return "{ " + body + " }" if body else "{}"
    if isinstance(value, datetime.date | datetime.time):  # TOML's own spelling: 1979-05-27
        return value.isoformat()
    if lenient:
        return repr(value)
    raise TypeError(f"cannot write {value!r} as TOML")


def toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_string(key)


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def toml_table(header: str, table: dict[str, Any]) -> list[str]:
    """The lines of one table: its header (`[camera]`, `[[objects]]`), then its keys."""
    return [header] + [f"{toml_key(k)} = {toml_value(v)}" for k, v in table.items()]


def toml_document(doc: dict[str, Any]) -> str:
    """Top-level values, then [tables], then [[arrays of tables]]; deeper tables go inline."""
    lines = [HEADER]
    for key, value in doc.items():
        if not isinstance(value, dict) and not _is_table_array(value):
            lines.append(f"{toml_key(key)} = {toml_value(value)}")
    for key, value in doc.items():
        if isinstance(value, dict):
            lines += ["", *toml_table(f"[{toml_key(key)}]", value)]
    for key, value in doc.items():
        if _is_table_array(value):
            for item in value:
                lines += ["", *toml_table(f"[[{toml_key(key)}]]", item)]
    return "\n".join(lines) + "\n"
