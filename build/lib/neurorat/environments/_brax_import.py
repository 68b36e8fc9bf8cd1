"""Import Brax, dropping only MJX's "Failed to import warp" lines.

MJX prints them (with ``print``, not a warning) when its optional GPU backend, NVIDIA Warp, is
absent; Warp is not used here. Anything else printed during the import is passed on.
"""

import contextlib
import io

_captured = io.StringIO()
with contextlib.redirect_stdout(_captured):
    import brax.envs.base  # noqa: F401
for _line in _captured.getvalue().splitlines():
    if not _line.startswith(("Failed to import warp", "Failed to import mujoco_warp")):
        print(_line)
