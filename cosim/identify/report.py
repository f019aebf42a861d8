"""What ``tras-cosim identify`` writes: ``identified.toml``, ``report.md`` and the figures.

``identified.toml`` is a ``[start_values.plant]`` table of the estimates (floats by ``repr``, so reading it gives
the same doubles), which a scenario or a campaign takes with the line ``start_values_from = "identified.toml"``
and ``tras-cosim run`` with ``--start-values``. A fit that did not converge is marked in all three: the first
line of ``identified.toml``, the verdict of ``report.md`` and the figures' titles.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..system.scenario_writer import toml_key, toml_value  # noqa: E402
from .defaults import MISFIT_ADVICE, NOT_CONVERGED  # noqa: E402
from .files import write_atomically  # noqa: E402
from .statistics import CORRELATION_LIMIT, FitResult  # noqa: E402

IDENTIFIED = "identified.toml"
REPORT = "report.md"
FIGURE_FIT = "fit_signals.png"
FIGURE_RESIDUALS = "fit_residuals.png"
UNITS = {"phi_m": "rad", "psi_m": "rad", "omega_main": "rpm", "omega_tail": "rpm"}
LABELS = {"phi_m": "azimuth phi", "psi_m": "pitch psi", "omega_main": "main rotor speed",
          "omega_tail": "tail rotor speed"}


def identified_toml(result: FitResult, source: str) -> str:
    """The text of ``identified.toml``."""
    status = ("converged" if result.converged
              else f"{NOT_CONVERGED}: best estimate after {result.evaluations} simulations")
    lines = [f"# Plant parameters identified from {source} by 'tras-cosim identify' ({status}).",
             "# Take them into a scenario or a campaign with: start_values_from = \"PATH/identified.toml\"",
             "# or into a run with: tras-cosim run SCENARIO --start-values PATH/identified.toml",
             "[start_values.plant]"]
    for p, value, se in zip(result.parameters, result.values, result.standard_errors, strict=True):
        lines.append(f"{toml_key(p.name)} = {toml_value(float(value))}    # {p.unit}, standard error {se:.3g}")
    if not result.converged:
        lines.insert(0, f"# {NOT_CONVERGED}: {result.message}")
    return "\n".join(lines) + "\n"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def report_text(result: FitResult, source: str, rotor_model: int, samples: int, period: float) -> str:
    """The text of ``report.md``."""
    verdict = ("converged" if result.converged else f"**{NOT_CONVERGED}**: the estimates below are the best "
               "found, not a minimum")
    lines = [f"# Identification from `{source}`", "",
             f"- fit: {verdict} ({result.message}); {result.evaluations} plant simulations, "
             f"{result.jacobians} Jacobians, {result.seconds:.1f} s",
             f"- data: {samples} samples at {period * 1e3:.4g} ms; compared at {len(result.points)} points "
             f"(every {result.points[1] * period * 1e3 if len(result.points) > 1 else 0:.3g} ms where the PWM holds, "
             "and wherever it changes)",
             f"- model: the plant FMU with rotor_model = {rotor_model}, ideal encoders and tachometers, from rest at "
             f"phi_0 = {result.start_values['phi_0']:.6g} rad, psi_0 = {result.start_values['psi_0']:.6g} rad",
             "- variance of the weighted residuals: "
             + ", ".join(f"{name} {v:.4g}" for name, v in result.residual_variance.items())
             + f" ({result.dof} degrees of freedom in all; near 1 where a signal's sigma is its noise level and the "
             "model fits)",
             ""]
    lines += [f"- note: {note}" for note in result.notes] + ([""] if result.notes else [])
    misfits = result.misfits()
    if misfits:
        lines += [f"- **the model does not fit** {misfit}" for misfit in misfits]
        lines += [f"- {MISFIT_ADVICE}", ""]
    lines += ["## Estimates", ""]
    rows = []
    for p, value, se, (low, high) in zip(result.parameters, result.values, result.standard_errors, result.intervals,
                                         strict=True):
        bound = " (at its bound)" if p.name in result.at_bound else ""
        rows.append([f"`{p.name}`", p.unit, f"{p.initial:.6g}", f"{value:.6g}{bound}", f"{se:.3g}",
                     f"{100 * se / abs(value) if value else float('inf'):.3g} %", f"[{low:.6g}, {high:.6g}]"])
    lines += _table(["parameter", "unit", "initial", "estimate", "standard error", "relative", "95 % interval"], rows)
    lines += ["", "## Correlation matrix", ""]
    corr = result.correlation
    lines += _table([""] + [f"`{n}`" for n in result.names],
                    [[f"`{n}`"] + [f"{c:+.3f}" if np.isfinite(c) else "n/a" for c in corr[i]]
                     for i, n in enumerate(result.names)])
    lines += ["", "## Fit per signal", ""]
    rms, rms0 = result.rms(), result.rms(result.initial_simulated)
    lines += _table(["signal", "unit", "sigma of its weight", "RMS at the initial values", "RMS at the estimate"],
                    [[LABELS[s], UNITS[s], f"{result.sigma[s]:.3g}", f"{rms0[s]:.3g}", f"{rms[s]:.3g}"]
                     for s in result.signals])
    poor = result.poorly_excited()
    lines += ["", "## Excitation", ""]
    if poor:
        lines += ["Poorly excited (a correlation above "
                  f"{CORRELATION_LIMIT} or an interval wider than the estimate):", ""] + [f"- {p}" for p in poor]
    else:
        lines += [f"Every parameter is well excited: no correlation above {CORRELATION_LIMIT}, every 95 % interval "
                  "narrower than its estimate."]
    lines += ["", "The intervals assume independent residuals; a model that does not fit leaves correlated "
              "residuals (see the figure of the residuals), and then they are too narrow.", "",
              f"![measured and simulated]({FIGURE_FIT})", "", f"![residuals]({FIGURE_RESIDUALS})", ""]
    return "\n".join(lines)


def write_figures(result: FitResult, time: np.ndarray, out: Path) -> list[Path]:
    """Measured against simulated per signal, and the residuals."""
    t = time[result.points]
    mark = "" if result.converged else f" ({NOT_CONVERGED})"
    paths = []
    for name, title, draw in ((FIGURE_FIT, "measured and simulated", True), (FIGURE_RESIDUALS, "residuals", False)):
        rows = len(result.signals)
        fig, axes = plt.subplots(rows, 1, figsize=(8, 2.2 * rows + 0.6), sharex=True, squeeze=False)
        fig.suptitle(f"identification: {title}{mark}")
        for j, (ax, signal) in enumerate(zip(axes[:, 0], result.signals, strict=True)):
            if draw:
                ax.plot(t, result.measured[:, j], lw=0.8, label=f"measured {signal}")
                ax.plot(t, result.simulated[:, j], lw=0.8, ls="--", label="simulated, at the estimate")
            else:
                ax.plot(t, result.simulated[:, j] - result.measured[:, j], lw=0.6,
                        label=f"simulated - measured {signal}")
            ax.set_ylabel(f"{LABELS[signal]} in {UNITS[signal]}")
            ax.grid(True, lw=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[-1, 0].set_xlabel("time t in s")
        fig.tight_layout()
        try:
            write_atomically(out / name, lambda temporary, figure=fig: figure.savefig(temporary, dpi=110))
        finally:
            plt.close(fig)
        paths.append(out / name)
    return paths


def write_outputs(result: FitResult, out: Path, source: str, rotor_model: int, time: np.ndarray,
                  period: float) -> list[Path]:
    """Every output into ``out`` (created), each file whole or absent."""
    out.mkdir(parents=True, exist_ok=True)
    paths = write_figures(result, time, out)
    report = report_text(result, source, rotor_model, len(time), period)
    write_atomically(out / REPORT, lambda temporary: temporary.write_text(report))
    identified = identified_toml(result, source)
    write_atomically(out / IDENTIFIED, lambda temporary: temporary.write_text(identified))
    return [out / IDENTIFIED, out / REPORT, *paths]
