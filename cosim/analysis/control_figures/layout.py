"""The finish every results figure shares: time axis, the activation time marked, grid, legends, a note."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from cosim.run.results_io import RunData  # noqa: E402


def finish(fig, axes, run: RunData, path: Path, note: str = "") -> Path:
    """Lay out ``fig`` over the run's time span, t_on dotted, the ``note`` below, and save it to ``path``."""
    for ax in axes:
        ax.set_xlim(run["time"][0], run["time"][-1])
        ax.axvline(run.t_on, color="0.6", lw=0.8, ls=":")
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time t in s")
    if note:
        fig.text(0.01, 0.01, note, fontsize=7, wrap=True, va="bottom")
    fig.tight_layout(rect=(0, 0.08 if note else 0, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
