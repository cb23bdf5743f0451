"""The old path of `termphong.util.limits`, kept for plugins and scripts written against it: the
same module object, so its names (and anything patched on it) are the new module's."""

import sys

from termphong.util import limits

sys.modules[__name__] = limits
