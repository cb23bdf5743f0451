"""The old path of `termphong.renderer.pipeline`, kept for plugins and scripts written against it:
the same module object, so its names (and anything patched on it) are the new module's."""

import sys

from termphong.renderer import pipeline

sys.modules[__name__] = pipeline
