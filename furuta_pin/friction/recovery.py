"""The four-step identification run end to end on simulated experiments (Acosta section 2.3).

:func:`recover` drives a decoupled arm with known LuGre parameters through the four
experiments of Fig. 3 (with the fixes documented in :mod:`furuta_pin.friction.identify`)
and returns the estimates beside the truth. It is what the recovery test and the
table in docs/friction.md run (``python -m furuta_pin.friction recover``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from furuta_pin.friction import experiments as ex
from furuta_pin.friction import identify as idf
from furuta_pin.plant.friction import LuGreParams

__all__ = ["DEFAULT_TRUE", "PLATEAU_SPEEDS", "Recovery", "Row", "recover"]

logger = logging.getLogger(__name__)

#: The test plant: Acosta Table 2's tau_c, tau_s, sigma2, v_s times K = 7.4 N m/V, with the
#: printed sigma0 = 30, sigma1 = 0.2389 (soft bristles: a presliding range of 16 counts).
DEFAULT_TRUE = LuGreParams(30.0, 0.2389, (0.0163, 0.0148), (1.656, 1.708), (2.930, 2.804), (0.93, 0.97))
DEFAULT_INERTIA = 0.0065  # [kg m^2] the acosta rig's motor + arm, Table 1

#: Step 3's plateau speeds as multiples of a guess of v_s (0.2 ... 2 times the guess).
PLATEAU_SPEEDS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.5, 2.0)


@dataclass(frozen=True)
class Row:
    """One parameter: its true value, the estimate, and the band the test requires."""

    name: str
    true: float
    recovered: float
    band: float  # [-] allowed relative error

    @property
    def error(self) -> float:
        """Relative error of the estimate [-]."""
        return self.recovered / self.true - 1.0


@dataclass(frozen=True)
class Recovery:
    """The estimates of all four steps, and the rows of the recovered-versus-true table."""

    estimate: LuGreParams
    inertia: tuple[float, float]  # [kg m^2] J_a from the (+) and (-) square-wave halves
    zeta: float  # [-] damping ratio of (2.37) behind sigma1
    rows: tuple[Row, ...]

    def markdown(self) -> str:
        """The recovered-versus-true table (docs/friction.md), with the zeta behind sigma1."""
        lines = ["| parameter | true | recovered | error | band |", "|---|---|---|---|---|"]
        lines += [
            f"| {r.name} | {r.true:.5g} | {r.recovered:.5g} | {100 * r.error:+.1f} % | {100 * r.band:.0f} % |"
            for r in self.rows
        ]
        lines.append(f"zeta of (2.37) behind sigma1: {self.zeta:.4f}")
        return "\n".join(lines)


def recover(
    true: LuGreParams = DEFAULT_TRUE,
    inertia: float = DEFAULT_INERTIA,
    ppr: int = 1024,
    h: float = 2e-4,
    v_s_guess: float = 0.93,
) -> Recovery:
    """Simulate the four experiments on the arm ``(inertia, true)`` and identify it again.

    Experiments (1 ms sample, ``ppr`` counts/rev): 1) a +-4 N m square wave of period 1 s
    for 4 s; 2) the slight PI ``k1 = 5, k2 = 20`` hunting a reference at +-0.1 rad/s for
    20 s; 3) closed-loop speed plateaus at ``PLATEAU_SPEEDS`` times ``v_s_guess``, 1.5 s
    each, in both directions (``v_s_guess`` [rad/s] is the experimenter's prior, e.g. the
    speed where the friction visibly falls); 4) a ramp to +-0.8 tau_s over 8 s and a presliding step of
    0.3 tau_s held 0.3 s.
    """
    plant = ex.ArmPlant(inertia, true, ppr=ppr, ts=1e-3, h=h)
    sq = ex.square_wave_experiment(plant, 4.0, 1.0, 4.0)
    r1 = [idf.coulomb_viscous_fit(sq.theta_arm, sq.tau, sq.t, direction=d, v_min=10.0) for d in (1, -1)]
    lc = ex.limit_cycle_experiment(plant, 5.0, 20.0, 0.1, 20.0)
    tau_s = idf.breakaway_torque(lc.tau, lc.t, 1.0)
    tau_c = (r1[0].tau_c, r1[1].tau_c)
    sigma2 = (r1[0].sigma2, r1[1].sigma2)
    j_a = float(np.mean([r.inertia for r in r1]))
    v_s = []
    for col, d in enumerate((1, -1)):
        log = ex.speed_plateau_experiment(plant, d * v_s_guess * np.array(PLATEAU_SPEEDS), 1.5)
        pl = idf.speed_plateaus(log.theta_arm, log.tau, log.t, 1.5)
        v_s.append(idf.stribeck_velocity_plateaus(tau_c[col], tau_s[col], sigma2[col], pl, direction=d))
    ramp = ex.ramp_experiment(plant, 0.8 * tau_s[0], 8.0)
    sigma0 = idf.presliding_stiffness(ramp.theta_arm, ramp.tau, tau_s[0])
    partial = LuGreParams(sigma0, 0.0, sigma2, tau_c, tau_s, tuple(v_s))  # type: ignore[arg-type]  # v_s is the (+, -) pair
    step_torque = 0.3 * tau_s[0]
    step = ex.step_response_experiment(plant, step_torque, 0.3)
    sigma1, zeta = idf.fit_sigma1(step.theta_arm, step.t, step_torque, j_a, partial)
    est = LuGreParams(sigma0, sigma1, sigma2, tau_c, tau_s, tuple(v_s))  # type: ignore[arg-type]  # v_s is the (+, -) pair
    rows: list[Row] = []
    for col, side in enumerate(("+", "-")):
        rows.append(Row(f"J_a ({side})", inertia, r1[col].inertia, 0.10))
    for name in ("tau_c", "tau_s", "sigma2"):
        for col, side in enumerate(("+", "-")):
            rows.append(Row(f"{name} ({side})", getattr(true, name)[col], getattr(est, name)[col], 0.10))
    for col, side in enumerate(("+", "-")):
        rows.append(Row(f"v_s ({side})", true.v_s[col], v_s[col], 0.25))  # type: ignore[index]  # a Pair after __post_init__
    rows.append(Row("sigma0", true.sigma0, sigma0, 0.25))
    rows.append(Row("sigma1", true.sigma1, sigma1, 0.25))
    return Recovery(est, (r1[0].inertia, r1[1].inertia), zeta, tuple(rows))
