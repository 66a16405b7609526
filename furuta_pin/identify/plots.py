"""Plots of an identification, before and after (matplotlib with the Agg backend, imported lazily).

* ``residual_time.png``: the held-out torque residual of each joint against time;
* ``residual_velocity.png``: the arm residual against the arm velocity (friction signatures);
* ``residual_features.png``: the arm and pendulum residual against each effect's feature;
* ``simulation.png``: simulated and measured angles of the held-out windows (a
  diverged window is drawn up to where it left the physical bound).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from furuta_pin.identify.pipeline import Identification
from furuta_pin.identify.simulate import fit_model, simulate_windows

__all__ = ["write_plots"]

logger = logging.getLogger(__name__)


#: What each effect's feature (:meth:`Effect.feature`) is, with its unit, for the axis labels.
FEATURE_LABELS: dict[str, str] = {
    "arm_spring": "arm angle [rad]",
    "base_tilt": "arm angle [rad]",
    "input_delay": "command rate [N m/s]",
    "motor_electrical": "command rate [N m/s]",
    "pendulum_offset": "pendulum angle [rad]",
    "torque_gain": "command [N m]",
    "viscous_pendulum": "pendulum rate [rad/s]",
}


def write_plots(ident: Identification, directory: str | Path) -> list[Path]:
    """Write the four figures into ``directory`` (created); returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    prep = ident.prepared
    idx = prep.kept("holdout")
    t = prep.log.t[idx]
    before, after = ident.nominal.residual_holdout, ident.final.residual_holdout
    paths = []

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(9, 5))
    for j, label in enumerate(("arm", "pendulum")):
        axes[j].plot(t, before[:, j], lw=0.8, label="before (URDF)")
        axes[j].plot(t, after[:, j], lw=0.8, label="after (final model)")
        axes[j].set_ylabel(f"{label} residual [N m]")
    axes[0].legend()
    axes[1].set_xlabel("t [s]")
    paths.append(out_dir / "residual_time.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    va = prep.interval_mean(prep.v[:, 0])[idx]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(va, before[:, 0], ".", ms=2, label="before")
    ax.plot(va, after[:, 0], ".", ms=2, label="after")
    ax.set_xlabel("arm velocity [rad/s]")
    ax.set_ylabel("arm residual [N m]")
    ax.legend()
    paths.append(out_dir / "residual_velocity.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    from furuta_pin.identify.effects import registry

    effects = [e for e in registry().values() if e.available(ident.context)]
    fig, axes = plt.subplots(len(effects), 2, figsize=(9, 2.0 * len(effects)), squeeze=False)
    for i, eff in enumerate(effects):
        f = eff.feature(ident.context)[idx]
        for j in range(2):
            ax = axes[i, j]
            ax.plot(f, before[:, j], ".", ms=1.5, label="before (URDF)")
            ax.plot(f, after[:, j], ".", ms=1.5, label="after (final model)")
            ax.set_title(f"{eff.name}: {'arm' if j == 0 else 'pendulum'}", fontsize=8)
            ax.set_xlabel(FEATURE_LABELS.get(eff.name, "arm velocity [rad/s]"), fontsize=7)
            ax.set_ylabel(f"{'arm' if j == 0 else 'pendulum'} residual [N m]", fontsize=7)
            ax.tick_params(labelsize=6)
            if i == 0 and j == 0:
                ax.legend(fontsize=6, markerscale=4)
    fig.tight_layout()
    paths.append(out_dir / "residual_features.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(9, 5))
    for label, fit, err in (
        ("before", ident.nominal, ident.sim_before),
        ("after", ident.final, ident.sim_after),
    ):
        w = err.sims  # the pipeline's own windows; simulated here only if it ran without simulations
        if w is None:
            w = simulate_windows(prep, *fit_model(ident.model, ident.base, fit), prep.split, prep.log.n)
        length = w.simulated.shape[0] // max(1, w.starts.size)
        tt = np.concatenate([prep.log.t[s : s + length] for s in w.starts]) if w.starts.size else np.zeros(0)
        bad = int(w.diverged.sum())
        note = f", {bad} window(s) diverged" if bad else ""
        for j in range(2):
            axes[j].plot(tt, w.simulated[:, j], lw=0.8, label=f"simulated {label}{note}")
        if label == "after":
            for j in range(2):
                axes[j].plot(tt, w.logged[:, j], "k", lw=0.6, label="measured")
    axes[0].set_ylabel("theta_arm [rad]")
    axes[1].set_ylabel("theta_pend [rad]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7)
    paths.append(out_dir / "simulation.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    logger.info("wrote plots %s", ", ".join(str(p) for p in paths))
    return paths
