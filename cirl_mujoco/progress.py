"""Progress bars for the long phases (experiments, evaluations, η cross-validation), on a terminal.

Bars go to stderr, so they would otherwise come before a late error's one line in a log or a pipe;
they are shown when stderr is a terminal, and `CIRL_MUJOCO_PROGRESS=1` (or `0`) forces them on (or
off) anywhere. Resumed runs and results are printed as lines whatever this says.
"""

from __future__ import annotations

import os
import sys

from tqdm import tqdm


def enabled() -> bool:
    forced = os.environ.get("CIRL_MUJOCO_PROGRESS")
    if forced in ("0", "1"):
        return forced == "1"
    return sys.stderr.isatty()


def progress(**kwargs) -> tqdm:
    """A tqdm bar on stderr, shown or not as the module docstring says."""
    return tqdm(file=sys.stderr, disable=not enabled(), dynamic_ncols=True, **kwargs)
