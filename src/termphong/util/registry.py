"""Plugins of one entry-point group, loaded once per process: the mechanism both plugin kinds
(shading models, occlusion methods) share, knowing neither of them.

A kind gives its group, a check of what an entry point names, and its error report. One broken
plugin never takes the others down: whatever it raises at import (even SystemExit; only Ctrl-C
goes through), a value the check refuses and a name already taken are reported by entry point.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
from collections.abc import Callable, Iterator, Sequence
from importlib.metadata import entry_points
from typing import Any, Generic, Protocol, TypeVar


class Plugin(Protocol):
    """What a registry needs of a plugin: a frozen dataclass with these fields."""

    name: str
    order: int  # sort key for listings
    distribution: str  # filled in by discovery: which package provided it


class Broken(Protocol):
    """A kind's report of one broken plugin: `str()` is one line naming it."""

    name: str


P = TypeVar("P", bound=Plugin)
E = TypeVar("E", bound=Broken)
Check = Callable[[str, Any], None]  # (entry point value, what it loaded); raises to refuse it


def load(group: str, check: Check, what: str) -> tuple[list[Any], list[tuple[str, str, str]]]:
    """Every entry point of `group`, loaded and checked: the plugins ordered by (order, name),
    `distribution` filled in, and (entry name, distribution, error) of each broken one. A
    plugin that raises anything at import, even SystemExit, is broken (only Ctrl-C goes
    through); so is one `check` refuses, and a second plugin of a `what` name already taken."""
    found: list[Any] = []
    errors: list[tuple[str, str, str]] = []
    for ep in entry_points(group=group):
        dist = ep.dist.name if ep.dist is not None else "?"
        try:
            plugin = ep.load()
            check(ep.value, plugin)
        except KeyboardInterrupt:  # the user's Ctrl-C, not the plugin's doing
            raise
        except BaseException as exc:  # sys.exit(3) at import must not take the others down
            errors.append((ep.name, dist, f"{type(exc).__name__}: {exc}"))
            continue
        if any(f.name == plugin.name for f in found):
            errors.append((ep.name, dist, f"duplicate {what} name {plugin.name!r}"))
            continue
        found.append(dataclasses.replace(plugin, distribution=dist))
    found.sort(key=lambda f: (f.order, f.name))
    return found, errors


class Registry(Generic[P, E]):
    """One plugin kind's entry points, discovered on first use and kept for the process.

    `report(name, distribution, error)` makes the kind's error of a plugin that failed to load;
    `unknown` is raised by `get` for a name no working plugin has, worded with `noun`."""

    def __init__(self, group: str, check: Check, what: str, report: Callable[[str, str, str], E],
                 unknown: type[Exception], noun: str) -> None:
        self.group = group
        self._check = check
        self._what = what
        self._report = report
        self._unknown = unknown
        self._noun = noun
        self._found: tuple[dict[str, P], list[E]] | None = None

    def discover(self, refresh: bool = False) -> tuple[dict[str, P], list[E]]:
        """(name -> plugin in (order, name) order, the broken ones' errors), loaded once;
        `refresh` scans the entry points again."""
        if self._found is None or refresh:
            found, broken = load(self.group, self._check, self._what)
            self._found = ({p.name: p for p in found}, [self._report(*b) for b in broken])
        return self._found

    def get(self, name: str, also: Sequence[str] = ()) -> P:
        """The working plugin `name`; else `unknown` with the broken plugin's report, or with the
        closest of the known names (`also`, then the plugins') as a hint."""
        found, errors = self.discover()
        if name in found:
            return found[name]
        broken = [e for e in errors if e.name == name]
        if broken:
            raise self._unknown(str(broken[0]))
        known = [*also, *found]
        close = difflib.get_close_matches(name, known, n=1)
        hint = f'; did you mean "{close[0]}"?' if close else ""
        raise self._unknown(f'unknown {self._noun} "{name}"{hint} '
                            f'(available: {", ".join(known) or "none"})')

    def mark_broken(self, error: E) -> E:
        """Move the plugin `error` names from the working ones to the broken ones, for this
        process (a plugin that loaded, then failed); the same error reported again is listed
        once."""
        found, errors = self.discover()
        found.pop(error.name, None)
        if error not in errors:
            errors.append(error)
        return error

    @contextlib.contextmanager
    def kept(self) -> Iterator[None]:
        """Whatever happens to the discovered plugins inside (a refresh, a plugin marked broken
        or added) is undone after: for tests, whose fake plugins must not outlive them."""
        found, errors = self.discover()
        saved = (dict(found), list(errors))
        try:
            yield
        finally:
            self._found = saved

    @contextlib.contextmanager
    def added(self, *plugins: P) -> Iterator[None]:
        """`plugins` discovered as if installed, until the block ends (a test's plugin that
        needs no entry point); a name already taken is replaced."""
        with self.kept():
            found, errors = self.discover()
            merged = {**found, **{p.name: p for p in plugins}}
            found.clear()
            found.update(sorted(merged.items(), key=lambda kv: (kv[1].order, kv[1].name)))
            yield
