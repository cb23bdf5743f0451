"""Editing a TOML file in place through tomlkit: comments, key order, blank lines and the
spelling of every value nobody changed stay byte for byte.

The text is cut into blocks, one per table header ([camera], each [[objects]] with its own
sub-tables), each a tomlkit document. A block owns the comment lines directly above its
header, so a removed table takes its comment with it; other comment paragraphs stay put.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from typing import Any

import tomlkit
from tomlkit.container import Container, OutOfOrderTableProxy
from tomlkit.items import AoT, Array, Comment, InlineTable, Item, Table

from termphong.scene.toml_out import toml_key, toml_table, toml_value

_LINE = re.compile(r"[^\n]*\n|[^\n]+\Z")
_BARE_HEADER = re.compile(r"\s*\[\[?\s*([\w-]+(?:\s*\.\s*[\w-]+)*)\s*\]\]?\s*(?:#.*)?\n?",
                          re.ASCII)
_LONE_LF = re.compile(r"(?<!\r)\n")
_BLANK_END = re.compile(r"\r?\n(?:[ \t]*\r?\n)+\Z")


@dataclass(eq=False)  # blocks are told apart by identity: two may hold the same text
class Block:
    """One header's text: `lead` (its comment), `body` (header, keys and sub-tables, a tomlkit
    document once it is edited) and `tail` (the blank and comment lines after its last key,
    which belong to no key)."""

    lead: str
    body: str
    tail: str
    name: str | None  # the table's name; None for the keys before the first header
    aot: bool = False  # [[name]]
    _doc: tomlkit.TOMLDocument | None = field(default=None, repr=False)

    @property
    def doc(self) -> tomlkit.TOMLDocument:
        """The body as a tomlkit document, parsed when first asked for (most blocks of a big
        file are never edited)."""
        if self._doc is None:
            self._doc = tomlkit.parse(self.body)
        return self._doc

    def text(self) -> str:
        if self._doc is None:
            return self.lead + self.body + self.tail
        # Blank lines after the last key belong to the tail: a removed key leaves none.
        doc = self._doc.as_string()
        return self.lead + _BLANK_END.sub(lambda m: m[0][:m[0].index("\n") + 1], doc) + self.tail

    @property
    def table(self) -> Item:
        """The block's table: the element of [[name]], the table of [name]."""
        item = self.doc[self.name]
        return item[0] if self.aot else item


class _Scanner:
    """Classifies lines as blank, comment, header or other (keys and the continuation lines of
    multi-line arrays and strings), tracking strings and brackets across lines."""

    def __init__(self) -> None:
        self.depth = 0
        self.quote: str | None = None  # the open multi-line string's delimiter

    def kind(self, line: str) -> str:
        bare = line.strip()
        if self.quote is None and self.depth == 0:
            if not bare:
                return "blank"
            if bare.startswith("#"):
                return "comment"
            if bare.startswith("["):
                return "header"
        self._scan(line)
        return "other"

    def _scan(self, line: str) -> None:
        i, n = 0, len(line)
        while i < n:
            if self.quote is not None:
                end = self._close(line, i)
                if end < 0:
                    return
                i, self.quote = end, None
                continue
            c = line[i]
            if c == "#":
                return
            if line.startswith(('"""', "'''"), i):
                self.quote, i = line[i:i + 3], i + 3
            elif c in "\"'":
                i = self._string_end(line, i)
            else:
                self.depth += (c in "[{") - (c in "]}")
                i += 1

    def _close(self, line: str, i: int) -> int:
        """The index after the open multi-line string's end, or -1 if it goes on."""
        while i < len(line):
            if self.quote == '"""' and line[i] == "\\":
                i += 2
            elif line.startswith(self.quote, i):  # type: ignore[arg-type]
                i += 3
                while i < len(line) and line[i] == self.quote[0]:  # type: ignore[index]
                    i += 1  # up to two quotes of the content end the string
                return i
            else:
                i += 1
        return -1

    @staticmethod
    def _string_end(line: str, i: int) -> int:
        quote, i = line[i], i + 1
        while i < len(line) and line[i] != quote:
            i += 2 if quote == '"' and line[i] == "\\" else 1
        return i + 1


def _header(line: str) -> tuple[str, int]:
    """(table name, depth of the header's key path) of a header line."""
    bare = _BARE_HEADER.fullmatch(line)
    if bare is not None:  # bare keys only, the usual case: quick
        parts = bare[1].split(".")
        return parts[0].strip(), len(parts)
    raw: Any = tomllib.loads(line)
    name = next(iter(raw))
    depth, value = 1, raw[name]
    while True:
        value = value[0] if isinstance(value, list) else value
        if not value:
            return name, depth
        value, depth = next(iter(value.values())), depth + 1


class TomlFile:
    """A TOML text as blocks; `text()` gives it back, byte-identical when nothing was edited."""

    def __init__(self, text: str) -> None:
        self.crlf = "\r\n" in text
        scanner = _Scanner()
        groups: list[list[tuple[str, str]]] = [[]]
        heads: list[tuple[str | None, bool]] = [(None, False)]
        for line in _LINE.findall(text):
            kind = scanner.kind(line)
            if kind == "header":
                name, depth = _header(line)
                aot = line.lstrip().startswith("[[")
                if name != heads[-1][0] or depth == 1:  # else: a sub-table of the block
                    groups.append([])
                    heads.append((name, aot and depth == 1))
            groups[-1].append((kind, line))
        self.blocks: list[Block] = []
        lead = ""
        for i, (group, (name, aot)) in enumerate(zip(groups, heads, strict=True)):
            end = len(group)
            while end and group[end - 1][0] in ("blank", "comment"):
                end -= 1
            start = len(group)
            if i + 1 < len(groups):  # the next header's comment: the comment lines above it
                while start > end and group[start - 1][0] == "comment":
                    start -= 1
                if start == 0:  # the file's opening comment stays the file's
                    start = len(group)
            if i == 0 and end == 0:  # no keys at the top: a new one follows the opening lines
                end = next((n for n in range(start, 0, -1) if group[n - 1][0] == "comment"), 0)
            body = "".join(line for _, line in group[:end])
            tail = "".join(line for _, line in group[end:start])
            self.blocks.append(Block(lead, body, tail, name, aot))
            lead = "".join(line for _, line in group[start:])

    def text(self) -> str:
        """The text, in the line endings it came with (new lines are written with "\n")."""
        text = "".join(block.text() for block in self.blocks)
        return _LONE_LF.sub("\r\n", text) if self.crlf else text

    @property
    def top(self) -> tomlkit.TOMLDocument:
        """The keys before the first header."""
        return self.blocks[0].doc

    def table(self, name: str) -> Item | None:
        """The table `name` wherever the file defines it: a [name] block, or at the top
        (an inline table or dotted keys, which tomlkit gives as a proxy once there are two)."""
        for block in self.blocks:
            if block.name == name and not block.aot:
                return block.table
        item = self.top.get(name)
        return item if isinstance(item, Table | InlineTable | OutOfOrderTableProxy) else None

    def elements(self, name: str) -> list[Block | InlineTable] | None:
        """The tables of the array `name`: its [[name]] blocks, or the inline tables of an
        array at the top; None if the file has no such array."""
        blocks = [b for b in self.blocks if b.name == name and b.aot]
        if blocks:
            return list(blocks)
        item = self.top.get(name)
        return list(item) if isinstance(item, Array) else None

    def remove(self, element: Block | InlineTable, name: str) -> None:
        """Remove a table of the array `name`, with its comment."""
        if isinstance(element, InlineTable):
            array = self.top[name]
            del array[_index(array, element)]
            return
        i = self.blocks.index(element)
        before = self.blocks[i - 1]
        before.tail = _without_blank_end(before.tail) + element.tail
        del self.blocks[i]

    def insert(self, name: str, plain: dict[str, Any], after: Block | InlineTable | None,
               order: list[str]) -> Block | InlineTable:
        """A new table of the array `name` after `after` (None: before the array's first, or
        where `order`, the sections' order, puts it when the array has none)."""
        item = self.top.get(name)
        if isinstance(item, Array):
            new = _item(plain)
            item.insert(_index(item, after) + 1 if after is not None else 0, new)
            return new
        return self._add_block(name, plain, after, order, aot=True)

    def add_table(self, name: str, plain: dict[str, Any], order: list[str]) -> None:
        """A new [name] table, where `order` (the sections' order) puts it."""
        self._add_block(name, plain, None, order, aot=False)

    def _add_block(self, name: str, plain: dict[str, Any], after: Block | InlineTable | None,
                   order: list[str], aot: bool) -> Block:
        assert not isinstance(after, InlineTable)
        header = f"[[{name}]]" if aot else f"[{name}]"
        text = "\n".join(toml_table(header, plain)) + "\n"
        new = Block("\n", text, "", name, aot)
        if after is None:
            after = self._place(name, order)
        i = self.blocks.index(after)
        new.tail, after.tail = after.tail, ""
        if i == 0 and not after.text():  # the file's first line: no blank line above
            new.lead = ""
        if not new.tail and i + 1 < len(self.blocks) and not self.blocks[i + 1].lead:
            new.tail = "\n"  # nor a header right below
        self.blocks.insert(i + 1, new)
        return new

    def _place(self, name: str, order: list[str]) -> Block:
        """The block a new `name` block follows: the first of its array's blocks' predecessor,
        else the last block of a section before it in `order`, else the top."""
        rank = order.index(name)
        for i, block in enumerate(self.blocks):
            if block.name == name:
                return self.blocks[i - 1]
        earlier = [b for b in self.blocks if b.name in order[:rank]]
        return earlier[-1] if earlier else self.blocks[0]


def _index(array: Array, element: Any) -> int:
    return next(i for i, item in enumerate(array) if item is element)


def _without_blank_end(gap: str) -> str:
    """A gap without the blank lines that ended it (those before a table that is removed)."""
    lines = _LINE.findall(gap)
    while lines and not lines[-1].strip():
        lines.pop()
    return "".join(lines)


def same(raw: Any, plain: Any) -> bool:
    """Whether a value as read equals one as it would be written (1 == 1.0, but True != 1)."""
    if isinstance(raw, dict) and isinstance(plain, dict):
        return raw.keys() == plain.keys() and all(same(raw[k], plain[k]) for k in raw)
    if isinstance(raw, list) and isinstance(plain, list):
        return len(raw) == len(plain) and all(map(same, raw, plain))
    numbers = (int, float)
    if type(raw) in numbers and type(plain) in numbers:
        return raw == plain
    return type(raw) is type(plain) and raw == plain


def _item(plain: Any) -> Item:
    """A new value as a new file spells it (a table inline, on one line)."""
    return tomlkit.value(toml_value(plain))


def set_value(table: Any, key: str, plain: Any) -> None:
    """`table[key] = plain`, rewriting only what differs: a table's or an array's unchanged
    members keep their spelling, a new key goes after the table's last, and a comment after
    the value stays in its column where the line leaves room."""
    old = table.get(key)
    if old is None:
        _add(table, key, _item(plain))
        return
    before = old.as_string()
    replacement = _edited(old, plain)
    if replacement is not None:
        table[key] = replacement
    new = table[key]
    if not isinstance(table, InlineTable) and new.trivia.comment:  # a line of its own
        text = new.as_string()
        if "\n" not in text and "\n" not in before:
            ws = len(new.trivia.comment_ws) - (len(text) - len(before))
            new.trivia.comment_ws = " " * max(1, ws)


def _edited(old: Item, plain: Any) -> Item | None:
    """`old` edited in place to read as `plain` (None), or the item to put in its place."""
    if same(old.unwrap(), plain):
        return None
    if isinstance(old, Table | InlineTable) and isinstance(plain, dict):
        for k in [k for k in old if k not in plain and isinstance(old, Table)]:
            remove_key(old, k)
        for k, v in plain.items():
            if k in old:
                replacement = _edited(old[k], v)
                if replacement is not None:
                    old[k] = replacement
            elif isinstance(old, Table):
                _add(old, k, _item(v))
        if isinstance(old, InlineTable) and set(old) != set(plain):
            return _respelt(old, plain)
        return None
    if isinstance(old, Array) and isinstance(plain, list) and len(old) == len(plain):
        for i, v in enumerate(plain):
            replacement = _edited(old[i], v)
            if replacement is not None:
                old[i] = replacement
        return None
    return _item(plain)


def set_element(array: Array, index: int, plain: Any) -> None:
    """`array[index] = plain`, rewriting only what differs (as `set_value`)."""
    replacement = _edited(array[index], plain)
    if replacement is not None:
        array[index] = replacement


def _add(table: Any, key: str, item: Item) -> None:
    """A new key after the table's last key: before its sub-tables and the comment above them
    (tomlkit would put it after that comment)."""
    container = table.value if isinstance(table, Table) else table
    body = container.body if isinstance(container, Container) else []
    headed = [i for i, (k, v) in enumerate(body)
              if k is not None and isinstance(v, Table | AoT) and not k.is_dotted()]
    if headed:
        keys = [i for i, (k, _) in enumerate(body[:headed[0]]) if k is not None]
        container._insert_at(keys[-1] + 1 if keys else 0, key, item)  # noqa: SLF001
    else:
        table[key] = item


def _respelt(old: InlineTable, plain: dict[str, Any]) -> Item:
    """An inline table with keys added or removed, the kept ones spelt as they were (tomlkit
    would leave a stray space or miss one)."""
    kept = {k.key: f"{k.as_string().strip()} = {v.as_string()}"
            for k, v in old.value.body if k is not None and k.key in plain}
    members = list(kept.values()) + [f"{toml_key(k)} = {toml_value(v)}"
                                     for k, v in plain.items() if k not in kept]
    pad = " " if old.as_string().startswith("{ ") or not len(old) else ""
    return tomlkit.value("{" + pad + ", ".join(members) + pad + "}" if members else "{}")


def remove_key(table: Any, key: str) -> None:
    """Remove `key` and the comment lines directly above it."""
    if isinstance(table, Table | tomlkit.TOMLDocument):
        body = table.value.body if isinstance(table, Table) else table.body
        at = next(i for i, (k, _) in enumerate(body) if k is not None and k.key == key)
        j = at - 1
        while j >= 0 and body[j][0] is None and isinstance(body[j][1], Comment):
            comment = body[j][1]
            comment.trivia.indent = comment.trivia.comment = comment.trivia.trail = ""
            j -= 1
    del table[key]

