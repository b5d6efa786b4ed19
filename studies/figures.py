"""Figures of the studies: matplotlib without a display, written atomically as PNG.

The studies only write files, so they draw on :class:`matplotlib.figure.Figure` objects
with the Agg canvas and never touch pyplot or an interactive backend. A broken
``MPLBACKEND`` in the environment (a backend name matplotlib does not know) would stop
``import matplotlib`` itself; it is set aside for this process, since no interactive
backend is used. A figure that cannot be drawn or written is a :class:`RunError`; the
studies write their tables first, so a failed figure never loses them.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from admissible_energy.dynamics.errors import AdmissibleError, RunError

from admissible_energy.studies.infra.atomic import write_with

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def new_figure(**kwargs: Any) -> "Figure":
    """A :class:`matplotlib.figure.Figure` (``Figure(**kwargs)``), importing matplotlib on first use."""
    _import_matplotlib()
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def save_png(fig: Any, path: str | Path, dpi: int = 120) -> None:
    """Write ``fig`` to ``path`` as PNG, atomically; any failure is a :class:`RunError`."""
    try:
        write_with(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    except AdmissibleError:
        raise
    except Exception as exc:  # matplotlib raises many kinds; a figure failing is the run's failure
        raise RunError(f"figure {str(path)!r} could not be drawn: {type(exc).__name__}: {exc}") from None


def _import_matplotlib() -> None:
    # Font fallbacks and the like are matplotlib's business, not the user's: errors only.
    logging.getLogger("matplotlib").setLevel(logging.ERROR)
    if "matplotlib" in sys.modules:
        return
    try:
        import matplotlib  # noqa: F401
    except ValueError as exc:
        if "backend" not in str(exc) or "MPLBACKEND" not in os.environ:
            raise
        # matplotlib read an unknown backend name from the environment; the Agg canvas
        # these figures draw on needs none.
        os.environ.pop("MPLBACKEND")
        for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
            del sys.modules[name]
        import matplotlib  # noqa: F401
