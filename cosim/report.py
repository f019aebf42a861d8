"""Figures equivalent to the paper's Figs. 6-11 and a Markdown report for a results folder."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .metrics import METRIC_DEFINITIONS, claim_results, tracking_metrics  # noqa: E402
from .results_io import RunData, read_run  # noqa: E402

FIGURES = (
    ("fig06_azimuth_tracking.png", "Fig. 6: trajectory tracking, azimuth"),
    ("fig07_pitch_tracking.png", "Fig. 7: trajectory tracking, pitch"),
    ("fig08_tracking_errors.png", "Fig. 8: tracking errors"),
    ("fig09_control_inputs.png", "Fig. 9: control inputs"),
    ("fig10_angular_velocities.png", "Fig. 10: estimated and true angular velocities"),
    ("fig11_disturbance_torques.png", "Fig. 11: estimated disturbance torques"),
)


def _axes(title: str, rows: int = 1):
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.6 * rows + 0.6), sharex=True, squeeze=False)
    fig.suptitle(title)
    return fig, axes[:, 0]


def _finish(fig, axes, run: RunData, path: Path) -> None:
    for ax in axes:
        ax.set_xlim(run["time"][0], run["time"][-1])
        ax.axvline(run.t_on, color="0.6", lw=0.8, ls=":")
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time t in s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(run: RunData) -> list[Path]:
    """The six figures, as PNG files in the run's folder."""
    t, out = run["time"], run.folder
    paths = [out / name for name, _ in FIGURES]
    for (axis, label), path, (_, title) in zip((("phi", "azimuth"), ("psi", "pitch")), paths[:2], FIGURES[:2],
                                               strict=True):
        fig, (ax,) = _axes(title)
        ax.plot(t, run[f"controller.{axis}_ref"], "k--", lw=1.0, label=f"desired {label} {axis}_d")
        ax.plot(t, run[f"plant.{axis}"], lw=1.0, label=f"{label} {axis} (true)")
        ax.plot(t, run[f"plant.{axis}_m"], lw=0.6, alpha=0.6, label=f"{label} {axis}_m (encoder)")
        ax.set_ylabel(f"{axis} in rad")
        _finish(fig, [ax], run, path)

    fig, axes = _axes(FIGURES[2][1], 2)
    active = t >= run.t_on  # before t_on the "reference" is just the measured pose
    for ax, (axis, label) in zip(axes, (("phi", "azimuth"), ("psi", "pitch")), strict=True):
        error = run[f"plant.{axis}"] - run[f"controller.{axis}_ref"]
        ax.plot(t[active], error[active], lw=0.8, label=f"e_{axis} = {axis} - {axis}_d ({label})")
        ax.set_ylabel("error in rad")
    _finish(fig, axes, run, paths[2])

    fig, axes = _axes(FIGURES[3][1], 2)
    axes[0].plot(t, run["controller.u_main"], lw=0.8, label="u_m main rotor (pitch)")
    axes[0].plot(t, run["controller.u_tail"], lw=0.8, label="u_t tail rotor (azimuth)")
    axes[0].set_ylabel("PWM (normalised)")
    axes[1].plot(t, run["controller.F_psi_cmd"], lw=0.8, label="F_psi commanded")
    axes[1].plot(t, run["controller.F_phi_cmd"], lw=0.8, label="F_phi commanded")
    axes[1].set_ylabel("thrust in N")
    _finish(fig, axes, run, paths[3])

    fig, axes = _axes(FIGURES[4][1], 2)
    for ax, axis in zip(axes, ("phi", "psi"), strict=True):
        ax.plot(t, run[f"plant.d{axis}"], lw=1.0, label=f"d{axis} true")
        ax.plot(t, run[f"controller.d{axis}_hat"], "--", lw=1.0, label=f"d{axis} estimated (EKF)")
        ax.set_ylabel(f"d{axis} in rad/s")
    _finish(fig, axes, run, paths[4])

    fig, axes = _axes(FIGURES[5][1], 2)
    for ax, axis in zip(axes, ("phi", "psi"), strict=True):
        ax.plot(t, run[f"controller.z_{axis}_hat"], lw=1.0, label=f"z_{axis} estimated (EKF)")
        injected = run.injected(f"plant.tau_dist_{axis}")
        if injected is not None:
            ax.plot(t, injected, "k--", lw=1.0, label=f"injected torque on {axis}")
        ax.set_ylabel("torque in N.m")
    _finish(fig, axes, run, paths[5])
    return paths


def _verdict(holds: bool) -> str:
    return "met" if holds else "NOT met"


def report_text(run: RunData, metrics: dict[str, float]) -> str:
    """The Markdown report of one run."""
    meta = run.meta
    results = claim_results(metrics)
    all_met = all(holds for _, _, holds in results)
    rtf = meta.get("real_time_factor")
    lines = [
        f"# Scenario `{meta['scenario']}`",
        "",
        f"{meta['steps']} communication steps of {meta['step_size'] * 1e3:g} ms, {meta['coupling']} coupling, "
        f"controller on at t_on = {run.t_on:g} s. Stepping took {meta['stepping_seconds']:.2f} s"
        + (f" (real-time factor {rtf:.1f})." if rtf is not None else "."),
        "",
    ]
    if run.partial:
        lines += [f"**Partial run ({run.status}): {meta.get('reason', '')}.** Everything below covers "
                  f"t = {run['time'][0]:g} s to {run['time'][-1]:g} s of the scenario's {meta['stop_time']:g} s.", ""]
    lines += [
        f"**Verdict: the paper's claims are {'all met' if all_met else 'NOT all met'}"
        f"{' on this part' if run.partial else ''}.**",
        "",
        "| Claim (Butt and Aschemann, Sec. 6) | Paper | Ours | Verdict |",
        "|---|---|---|---|",
    ]
    for claim, value, holds in results:
        lines.append(f"| {claim.text} | {claim.bound:g} rad | {value:.4f} rad | {_verdict(holds)} |")
    lines += [
        "",
        "| Metric | Azimuth phi | Pitch psi |",
        "|---|---|---|",
        f"| largest steady-state error (rad) | {metrics['steady_max_phi']:.4f} | {metrics['steady_max_psi']:.4f} |",
        f"| largest transient error (rad) | {metrics['transient_max_phi']:.4f} | "
        f"{metrics['transient_max_psi']:.4f} |",
        f"| RMS error (rad) | {metrics['rms_phi']:.4f} | {metrics['rms_psi']:.4f} |",
        f"| RMS PWM (tail for phi, main for psi) | {metrics['effort_rms_u_tail']:.4f} | "
        f"{metrics['effort_rms_u_main']:.4f} |",
        f"| mean abs. PWM change per sample | {metrics['effort_mean_du_tail']:.2e} | "
        f"{metrics['effort_mean_du_main']:.2e} |",
        "",
        f"Steady state covers {metrics['steady_seconds']:.1f} s of the run.",
        "",
        "## Definitions",
        "",
    ]
    lines += [f"- {line}" for line in METRIC_DEFINITIONS]
    lines += ["", "## Figures", ""]
    lines += [f"![{title}]({name})" for name, title in FIGURES]
    return "\n".join(lines) + "\n"


def write_report(folder: Path) -> Path:
    """Figures and ``report.md`` for one results folder; returns the report's path."""
    run = read_run(folder)
    metrics = tracking_metrics(run.columns, run.data, run.t_on)
    write_figures(run)
    path = Path(folder) / "report.md"
    path.write_text(report_text(run, metrics))
    return path


def write_summary(folders: list[Path], path: Path) -> tuple[Path, bool]:
    """One table over several results folders: each scenario against the paper's claims.

    Returns the file written and whether every scenario meets every claim."""
    lines = ["# tras-cosim: tracking errors against the paper's claims", "",
             "| Scenario | " + " | ".join(c.text for c, _, _ in claim_results(_dummy())) + " | All met |",
             "|---|" + "---|" * (len(claim_results(_dummy())) + 1)]
    all_met = True
    for folder in folders:
        run = read_run(folder)
        results = claim_results(tracking_metrics(run.columns, run.data, run.t_on))
        all_met &= all(h for _, _, h in results)
        cells = [f"{value:.4f} ({_verdict(holds)})" for _, value, holds in results]
        verdict = "yes" if all(h for _, _, h in results) else "**no**"
        link = f"[{run.meta['scenario']}]({Path(folder).name}/report.md)"
        lines.append(f"| {link} | " + " | ".join(cells) + f" | {verdict} |")
    lines += ["", "Values in rad. Definitions are in each scenario's report."]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path), all_met


def _dummy() -> dict[str, float]:
    from .metrics import PAPER_CLAIMS
    return {c.metric: 0.0 for c in PAPER_CLAIMS}
