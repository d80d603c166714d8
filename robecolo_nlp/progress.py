"""Progress messages through the standard ``logging`` module.

Every stage reports to the logger ``robecolo_nlp`` at level INFO (the solver's per-stage
lines, the sweep's decisions, the cascade's stages); functions that take a ``log``
argument use ``info`` by default and accept any callable of one string instead (e.g. a
GUI's status line, or ``lambda *a: None`` to silence one call).  The library itself adds
no handler: the command line shows INFO on standard output (``-q``: warnings only, ``-v``:
debug too), and a script calls ``show_progress()`` or configures ``logging`` itself.
"""
from __future__ import annotations

import logging
import sys

LOGGER = logging.getLogger("robecolo_nlp")
LOGGER.addHandler(logging.NullHandler())


def info(*parts):
    """One progress line (the parts joined by spaces, as ``print`` would)."""
    LOGGER.info(" ".join(str(p) for p in parts))


def show_progress(level="INFO", stream=None):
    """Show the library's progress lines on ``stream`` (default: standard output at the
    time of the call) at ``level`` ("DEBUG", "INFO", "WARNING", ...); returns the handler.
    Calling it again replaces the handler it added before."""
    for handler in list(LOGGER.handlers):
        if getattr(handler, "_robecolo_progress", False):
            LOGGER.removeHandler(handler)
    handler = logging.StreamHandler(stream if stream is not None else sys.stdout)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler._robecolo_progress = True
    LOGGER.addHandler(handler)
    LOGGER.setLevel(level)
    return handler
