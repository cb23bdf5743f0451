"""The old path of `termphong.occlusion.raytrace`, kept for plugins and scripts written against it:
the same module object, so its names (and anything patched on it) are the new module's."""

import sys

from termphong.occlusion import raytrace

sys.modules[__name__] = raytrace
