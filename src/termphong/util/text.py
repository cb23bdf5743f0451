"""Text from files and plugins, made safe to show on a terminal.

A scene's key names, a mesh's path or a plugin's description may hold control characters: ESC
starts a sequence that can set the window title or write the clipboard (OSC 52). Everything
that shows such text (CLI stderr, scene and mesh errors, the viewer's notices, status bar and
panel) passes it through `safe_text` first.
"""

from __future__ import annotations

import re

# C0 controls (tab and newline included: a message is one line), DEL and the C1 controls,
# which some terminals read as ESC-sequences of their own (0x9b is CSI).
_CONTROLS = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def safe_text(text: object) -> str:
    """str(text) with every C0/C1 control character and DEL shown as \\xNN.

    Printable unicode is kept as it is; a backslash is not doubled, so safe_text is idempotent
    and an already escaped message stays readable.
    """
    return _CONTROLS.sub(lambda m: f"\\x{ord(m[0]):02x}", str(text))
