"""Modal screens: the `?` list of every binding, and the unsaved-edits question on quit. The
list is read from the app's own key table (keys.py), so it cannot go stale; then the status bar
in full (a narrow bar shortens its entries and drops the least important), and how to get more
colours where there is a known way (256 colours over SSH).
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Label, Static

from termphong.terminal.env import is_ssh

SSH_COLOUR_HINT = (
    "256 colours over SSH: OpenSSH does not forward COLORTERM. If your terminal draws 24-bit "
    "colour, forward it: on the client `SendEnv COLORTERM` in ~/.ssh/config and on the server "
    "`AcceptEnv COLORTERM` in sshd_config; or, with OpenSSH 7.8+, only on the client: "
    "`SetEnv COLORTERM=truecolor`. Or start termphong with --colors truecolor."
)


def colour_hint(mode: str, env: Mapping[str, str]) -> str | None:
    """How to get more colours, when there is a known way: 256 colours in an SSH session."""
    return SSH_COLOUR_HINT if mode == "256" and is_ssh(env) else None


class HelpScreen(ModalScreen[None]):
    """Every key and mouse action, from the app's own bindings (so the list cannot go stale)."""

    BINDINGS = [Binding("escape,q,question_mark", "dismiss", "Close")]

    def __init__(self, rows: list[tuple[str, str]]) -> None:
        super().__init__()
        self.rows = rows

    def compose(self) -> ComposeResult:
        table = Table.grid(padding=(0, 2))
        table.add_column(style="bold", no_wrap=True)
        table.add_column()
        for keys, description in self.rows:
            # Text, not str: Rich would parse "[" (a key, or in a plugin's name) as markup
            table.add_row(Text(keys), Text(description))
        with VerticalScroll(id="help"):
            yield Label("termphong: keys and mouse", classes="title")
            yield Static(table)
            details = getattr(getattr(self.app, "status", None), "details", None)
            if callable(details) and (entries := details()):
                # the status bar in full: a narrow one drops reasons and entries
                status = Table.grid(padding=(0, 2))
                status.add_column(style="bold", no_wrap=True)
                status.add_column()
                for title, text in entries:
                    status.add_row(Text(title), Text(text))
                yield Label("status bar, in full", classes="title")
                yield Static(status, id="status-details")
            hint = colour_hint(getattr(self.app, "color_mode", ""), os.environ)
            if hint:
                yield Static(hint, id="colour-hint", markup=False)
            yield Label("escape, q or ? closes this", classes="hint")

    def action_dismiss(self) -> None:
        self.dismiss(None)


class ConfirmQuit(ModalScreen[str]):
    """Dismisses with "save", "quit" or "cancel"."""

    BINDINGS = [
        Binding("s", "choose('save')", "Save and quit"),
        Binding("q,y", "choose('quit')", "Quit without saving"),
        Binding("escape,n,c", "choose('cancel')", "Cancel"),
    ]

    def compose(self) -> ComposeResult:
        with Vertical(id="confirm"):
            yield Label("The scene has unsaved edits.", classes="title")
            yield Label("[b]s[/b] save and quit    [b]q[/b] quit without saving    "
                        "[b]escape[/b] keep editing", markup=True)

    def action_choose(self, choice: str) -> None:
        self.dismiss(choice)
