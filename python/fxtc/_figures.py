"""The figures of the report writers (:mod:`fxtc.claims.report`, :mod:`fxtc.montecarlo.report`).

A report figure is a :class:`matplotlib.figure.Figure` built without
:mod:`matplotlib.pyplot`, as in :mod:`fxtc.plotting`: no backend is selected, no global figure
registry is touched and nothing needs closing, so the writers work under any backend and in
worker processes. :func:`report_figure` builds one, :func:`save_report_figure` writes it at
the resolution of every report file.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from fxtc._atomic import write_with

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["REPORT_DPI", "report_figure", "save_report_figure"]

#: Resolution [dots per inch] of every figure a report writes.
REPORT_DPI = 110


def report_figure(figsize: tuple[float, float], **options: Any) -> Figure:
    """Return a new figure outside the pyplot registry.

    Parameters
    ----------
    figsize : tuple of float
        Width and height [in].
    **options
        Further arguments of :class:`matplotlib.figure.Figure` (e.g. ``layout``).

    Returns
    -------
    matplotlib.figure.Figure
        The empty figure; draw into ``fig.subplots(...)``.
    """
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, **options)


def save_report_figure(fig: Figure, path: Path) -> Path:
    """Write a report figure at :data:`REPORT_DPI`.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : pathlib.Path
        The file; its suffix names the format.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=REPORT_DPI))
    return path
