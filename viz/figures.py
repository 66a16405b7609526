"""The run figure, in the manner of Hernández-Guzmán Fig. 15.8 and Fig. 15.13.

Panels against time: the arm angle, the pendulum angle, the applied torque,
the energy E and the Lyapunov function V (15.12); and the pendulum's phase
portrait with the homoclinic orbit (the curve of Fig. 15.3, ``E = 0`` with the
arm at rest) dashed, drawn around every multiple of 2 pi the run visits.
The orbit is the square-root form (the printed (15.11) misplaces the square
root, see :func:`furuta_pin.model.closed_form.hernandez_guzman.homoclinic_velocity`).

matplotlib is imported lazily with the Agg backend.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from furuta_pin.controllers.swingup_textbook import TextbookGains, lyapunov_V
from furuta_pin.model.closed_form.hernandez_guzman import TextbookParams, homoclinic_velocity
from furuta_pin.sim.log import SimLog

__all__ = ["homoclinic_curve", "plot_run"]

logger = logging.getLogger(__name__)


def homoclinic_curve(p: TextbookParams, center: float, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Points ``(theta_pend, dtheta_pend)`` of the closed homoclinic orbit around ``center`` [rad].

    The orbit joins the upright ``center - pi`` ... ``center + pi``: upper branch positive speed.
    """
    th = np.linspace(center - math.pi, center + math.pi, n)
    w = homoclinic_velocity(p, th)
    return np.concatenate([th, th[::-1]]), np.concatenate([w, -w[::-1]])


def plot_run(
    log: SimLog,
    path: str | Path,
    params: TextbookParams | None = None,
    gains: TextbookGains | None = None,
    title: str | None = None,
) -> Path:
    """Write the figure of a run to ``path`` (PNG) and return the path.

    Args:
        log: the run.
        path: the output file.
        params: (15.9) parameters for the homoclinic orbit (none: no orbit drawn).
        gains: gains of V (15.12) (default: the Fig. 15.8 gains).
        title: the figure title.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    gains = gains or TextbookGains.fig_15_8()
    V = lyapunov_V(gains, log.energy, log.x)
    fig = plt.figure(figsize=(11, 8), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    t = log.t
    panels = [
        (grid[0, 0], log.x[:, 0], r"$\theta_{arm}$ [rad]"),
        (grid[1, 0], log.x[:, 1], r"$\theta_{pend}$ [rad]"),
        (grid[2, 0], log.tau, r"$\tau$ [N m]"),
        (grid[0, 1], log.energy, "E [J]"),
        (grid[1, 1], V, f"V (15.12) [K_E={gains.kE:g}, k_w={gains.kw:g}, k_th={gains.kth:g}]"),
    ]
    balance = log.mode == "balance"
    t_catch = log.first_time_in_mode("balance")
    for spec, y, label in panels:
        ax = fig.add_subplot(spec)
        ax.plot(t, y, lw=1.0)
        if t_catch is not None:
            ax.axvline(t_catch, color="0.5", ls=":", lw=1.0)
        ax.set_ylabel(label)
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
    ax = fig.add_subplot(grid[2, 1])
    ax.plot(log.x[~balance, 1], log.x[~balance, 3], lw=0.8, label="swing-up")
    if balance.any():
        ax.plot(log.x[balance, 1], log.x[balance, 3], lw=0.8, label="balance")
    if params is not None:
        lo, hi = float(np.min(log.x[:, 1])), float(np.max(log.x[:, 1]))
        turns = range(
            math.floor((lo - math.pi) / (2 * math.pi)), math.ceil((hi + math.pi) / (2 * math.pi)) + 1
        )
        centers = [
            math.pi + 2 * math.pi * c
            for c in turns
            if lo - math.pi <= math.pi + 2 * math.pi * c <= hi + math.pi
        ]
        for i, c in enumerate(centers[:12]):
            th, w = homoclinic_curve(params, c)
            ax.plot(th, w, "k--", lw=0.8, label="homoclinic orbit (15.11)" if i == 0 else None)
    ax.set_xlabel(r"$\theta_{pend}$ [rad]")
    ax.set_ylabel(r"$\dot\theta_{pend}$ [rad/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    if title:
        fig.suptitle(title)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    logger.info("wrote %s", path)
    return path
