"""Plots of a replay (and of its truth, for validation): matplotlib Agg, deterministic PNG."""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ['import_in_background', 'plot_replay']

_SHADE = {'WARN': ('#f2b705', 0.25), 'ERROR': ('#d62828', 0.25), 'STALE': ('#7f7f7f', 0.2)}

_MARGINS = {'left': 0.11, 'right': 0.98, 'bottom': 0.053, 'top': 0.969, 'hspace': 0.14}
"""The panels' place in the figure (fractions of its width and height).

Fixed rather than fitted by ``Figure.tight_layout``, which drew every label once more to
measure it: 25-50 % of the plot's time, and the plot was most of a 30 s drive's replay in a
fleet (0.2 of 0.4 s).  The labels are the same for every drive and the tick labels a few
characters (matplotlib moves a long common part into the axis' offset text), so one layout
serves: these are the margins ``tight_layout`` chose for the benchmarks' drives, the synthetic
manoeuvres and a 600 s drive (left 0.084-0.107, widened to 0.11).
"""


_importing: threading.Thread | None = None
"""The thread of ``import_in_background`` (``None`` before it is called)."""


def _import_matplotlib() -> None:
    """Import matplotlib, select the Agg backend, import pyplot (``plot_replay``'s first step)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot


def _import_quietly() -> None:
    try:
        _import_matplotlib()
    except BaseException:   # plot_replay's own import then says what is wrong
        pass


def import_in_background() -> None:
    """Start importing matplotlib in a daemon thread, for a ``plot_replay`` to come.

    The import takes 0.3-0.4 s of interpreter time, a tenth of a 600 s drive's whole replay.
    The replay starts it as its estimate goes into the compiled loop, which releases the
    interpreter (numba ``nogil``), so that the import runs on another core meanwhile (on a
    single core it only moves).  ``plot_replay`` joins the thread before its own import, so
    that nothing of matplotlib is set up by two threads at once.  The replay's own thread
    imports no module from the estimate's start to that join (``test_bag_replay.py::
    test_bag_tools_run_without_rclpy``), so the two never wait on each other's imports.
    Once only per process: a second call, or one after matplotlib is imported, does nothing.
    """
    global _importing
    import sys

    if _importing is not None or 'matplotlib.pyplot' in sys.modules:
        return
    _importing = threading.Thread(target=_import_quietly, name='import matplotlib',
                                  daemon=True)
    _importing.start()


def plot_replay(path: Path, table: Mapping[str, np.ndarray], intervals: Sequence[dict], *,
                title: str = '', truth: Mapping[str, np.ndarray] | None = None,
                lifts: Sequence[float] = ()) -> Path:
    """Five panels against time: a_y, roll, LTR, TTR, lateral slosh force.

    Args:
        path: PNG to write.
        table: Replay columns (``replay.COLUMNS``), ``t`` in s from the first estimate.
        intervals: ``{level, start, end}`` warning intervals (s, same time base), shaded.
        title: Figure title.
        truth: Optional ground truth on the same time base: ``t`` and any of ``ltr``,
            ``roll``, ``lateral_acceleration``, ``force_y``.
        lifts: Truth wheel-lift times, s (vertical lines).

    Returns:
        ``path``.
    """
    if _importing is not None:
        _importing.join()
    _import_matplotlib()
    import matplotlib.pyplot as plt

    t = table['t']
    ttr = np.where(np.isfinite(table['ttr']), table['ttr'], np.nan)
    panels = [('lateral_acceleration', 'a_y [m/s²]', table['lateral_acceleration'], 1.0),
              ('roll', 'roll [rad]', table['roll'], 1.0),
              ('ltr', 'LTR [-]', table['ltr'], 1.0),
              ('ttr', 'TTR [s]', ttr, 1.0),
              ('force_y', 'slosh F_y [kN]', table['force_y'], 1e-3)]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(9.0, 11.0), dpi=100,
                             gridspec_kw=_MARGINS)
    for ax, (key, label, y, scale) in zip(axes, panels, strict=True):
        for iv in intervals:
            colour, alpha = _SHADE.get(iv['level'], ('#7f7f7f', 0.2))
            ax.axvspan(iv['start'], max(iv['end'], iv['start'] + 1e-3), color=colour,
                       alpha=alpha, lw=0)
        ax.plot(t, y * scale, lw=1.0, color='#1f4e79', label='estimate')
        if truth is not None and key in truth:
            ax.plot(truth['t'], np.asarray(truth[key]) * scale, lw=1.0, ls='--',
                    color='#2a9d8f', label='truth')
        for when in lifts:
            ax.axvline(when, color='#d62828', lw=0.8, ls=':')
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
    if truth is not None:
        axes[0].legend(loc='upper right', fontsize=8)
    if np.isfinite(ttr).any():
        axes[3].set_ylim(0.0, max(1.0, math.ceil(float(np.nanmax(ttr)))))
    else:
        axes[3].text(0.5, 0.5, 'no rollover predicted within the horizon', ha='center',
                     va='center', transform=axes[3].transAxes, fontsize=9, color='#555555')
        axes[3].set_ylim(0.0, 1.0)
    axes[-1].set_xlabel('t [s] (from the first estimate)')
    axes[0].set_title(title + '  (shaded: WARN yellow, ERROR red, STALE grey)', fontsize=9)
    fig.savefig(path, format='png', metadata={'Software': None})
    plt.close(fig)
    return path
