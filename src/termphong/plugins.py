"""The old path of `termphong.shading.registry`, kept for plugins and scripts written against it:
the same module object, so its names (and anything patched on it) are the new module's."""

import sys

from termphong.shading import registry

sys.modules[__name__] = registry
