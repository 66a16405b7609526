"""The four-step LuGre identification of Acosta section 2.3, ported from Appendix B.

Each step takes sampled logs of the decoupled arm (angle ``x`` [rad], control ``u``
[N m, or volts if the whole identification is done in volts], time ``t`` [s]):

1. :func:`coulomb_viscous_fit` (B.1): least squares of (2.31), ``u = J_a dv/dt + sigma2 v + tau_c sgn(v)``,
   on a square-wave response, for one direction of motion;
2. :func:`breakaway_torque` (B.2): ``tau_s`` as the extreme controls of the limit cycle under a
   slight PI;
3. :func:`stribeck_velocity` (B.3): ``v_s`` by least squares of (2.35), ``v^2 = v_s^2 ln(gamma)``,
   with ``gamma`` from (2.36), on a slow sinusoid;
4. :func:`bristle_stiffness` (B.4): ``sigma0 = du / dx`` between two presliding points of a slow
   ramp, and ``sigma1`` from (2.38), ``sigma1 = 2 zeta sqrt(sigma0 J_a) - sigma2``.

Fixes to the printed MATLAB (see docs/friction.md):

* B.3's ``gamma`` line has unbalanced parentheses,
  ``((Fs-Fc) / (u - J v_dot)) * sign(v) - Fc)``; it is implemented as (2.36),
  ``gamma = (Fs - Fc) / ((u - J v_dot) sgn(v) - Fc)``;
* the selection loops compact the arrays in place (``v(k) = v(i)`` with ``k <= i``, and
  in B.3 ``v(q) = v(i)^2`` turns ``v`` into ``v^2`` while it is still being read); they
  are boolean masks here, so no index is reused;
* B.3 differentiates the quantised angle twice without filtering; it uses B.1's
  first-order filter here (with raw second differences of a 1024-count encoder the
  acceleration is noise), and optionally includes the viscous term ``sigma2 v`` that
  (2.33) drops;
* B.4 asks the user for the two points and for the "microscopic damping" ``zeta``:
  :func:`presliding_points` picks the points from a ramp log (the first and last encoder
  transitions with ``|u|`` below a fraction of ``tau_s``), and :func:`damping_ratio`
  estimates ``zeta`` from the overshoot of a presliding step response.

Why v_s and sigma1 failed, and the method that recovers them (docs/friction.md has the
numbers):

* step 1: the second difference of the quantised angle is noise *in a regressor*, which
  biases J_a low (errors in variables); :func:`coulomb_viscous_fit` filters ``sgn(v)`` with the same
  filter as the other columns, so a 30 ms filter is unbiased, and uses it;
* step 3: under an open-loop torque the arm has no stable speed on the falling part of
  the Stribeck curve, so B.3's slow sinusoid never satisfies (2.32).
  :func:`speed_plateaus` + :func:`stribeck_velocity_plateaus` apply (2.35)-(2.36) with
  ``dv/dt = 0`` to closed-loop constant-speed plateaus
  (:func:`furuta_pin.friction.experiments.speed_plateau_experiment`);
* step 4: the presliding curve of (2.28) bends (``du/dx = sigma0 (1 - u / tau_s)``), so
  B.4's chord is low; :func:`presliding_stiffness` fits the integrated curve. ``zeta``
  of (2.37) is not observable from an overshoot through a 1024-count encoder (and the
  LuGre hysteresis adds amplitude-dependent damping); :func:`fit_sigma1` fits sigma1 to
  the encoder transitions of a presliding step by simulating the LuGre model of steps 1
  to 4, and reports the equivalent ``zeta`` of (2.38).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from furuta_pin.errors import DataError
from furuta_pin.plant.friction import LuGreParams

__all__ = [
    "SpeedPlateaus",
    "Step1Result",
    "damping_ratio",
    "fit_sigma1",
    "presliding_points",
    "presliding_stiffness",
    "sigma1_from_zeta",
    "speed_plateaus",
    "coulomb_viscous_fit",
    "breakaway_torque",
    "stribeck_velocity",
    "stribeck_velocity_plateaus",
    "bristle_stiffness",
    "transitions",
    "tustin_lowpass",
]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Step1Result:
    """Result of step 1 for one direction (Appendix B.1 ``theta = [J sigma2 Fc]``).

    Attributes:
        inertia: J_a.
        sigma2: viscous coefficient.
        tau_c: Coulomb level (magnitude).
        n_samples: samples used by the least squares.
    """

    inertia: float  # [kg m^2]
    sigma2: float  # [N m s/rad]
    tau_c: float  # [N m]
    n_samples: int


def _arrays(x: np.ndarray, u: np.ndarray, t: np.ndarray, need: int, step: str) -> tuple[np.ndarray, ...]:
    x, u, t = (np.asarray(a, dtype=float).reshape(-1) for a in (x, u, t))
    if not (x.shape == u.shape == t.shape):
        raise DataError(f"{step}: position, control and time must have the same length")
    if x.size < need:
        raise DataError(f"{step}: needs at least {need} samples, got {x.size}")
    for name, a in (("theta_arm", x), ("tau", u), ("t", t)):
        if not np.all(np.isfinite(a)):
            raise DataError(f"{step}: column '{name}' contains NaN or infinite values")
    if np.any(np.diff(t) <= 0.0):
        raise DataError(f"{step}: column 't' must increase strictly")
    return x, u, t


def tustin_lowpass(signal: np.ndarray, tau: float, T: float) -> np.ndarray:
    """``1 / (tau s + 1)`` discretised with Tustin at ``T`` (MATLAB ``c2dm(1, [tau 1], T, 'tustin')``)."""
    a = 2.0 * tau + T
    num = np.array([T, T]) / a
    den = np.array([1.0, (T - 2.0 * tau) / a])
    out: np.ndarray = lfilter(num, den, signal)
    return out


def _rates(x: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``v = diff(x)/T; v(n) = v(n-1)`` and the same for ``v_dot`` (Appendix B.1)."""
    v = np.empty_like(x)
    v[:-1] = np.diff(x) / T
    v[-1] = v[-2]
    a = np.empty_like(x)
    a[:-1] = np.diff(v) / T
    a[-1] = a[-2]
    return v, a


def coulomb_viscous_fit(
    x: np.ndarray,
    u: np.ndarray,
    t: np.ndarray,
    direction: int = 1,
    v_min: float = 1.0,
    tau_filter: float = 0.03,
) -> Step1Result:
    """Step 1 (Appendix B.1): J_a, sigma2 and tau_c by least squares of (2.31).

    Args:
        x: arm angle [rad] of a square-wave experiment.
        u: control [N m].
        t: sample times [s].
        direction: +1 for the (+) column, -1 for the (-) column.
        v_min: only samples with ``direction * v_filtered > v_min`` are used [rad/s].
        tau_filter: time constant of the Tustin low-pass on ``u``, ``v``, ``dv/dt``
            and ``sgn(v)`` [s].

    The regressor ``sgn(v)`` is the *filtered* sign, ``F[sgn(v)]``, so that every column
    went through the same linear filter and (2.31) holds exactly between the filtered
    signals (B.1 takes ``sign`` of the filtered speed, which differs from it for one filter
    time after each reversal). Then a longer filter is free of bias, and it is needed: the
    second difference of a 1024-count encoder is noise in the regressor ``dv/dt``
    (errors in variables), which biases J_a low (-7 % at 10 ms, -1.6 % at 30 ms; see
    docs/friction.md).

    Raises:
        DataError: bad arrays, or fewer than 10 samples move faster than ``v_min``.
    """
    x, u, t = _arrays(x, u, t, 10, "step 1")
    T = float(np.mean(np.diff(t)))
    v, v_dot = _rates(x, T)
    u_f = tustin_lowpass(u, tau_filter, T)
    v_f = tustin_lowpass(v, tau_filter, T)
    a_f = tustin_lowpass(v_dot, tau_filter, T)
    s_f = tustin_lowpass(np.sign(v), tau_filter, T)
    sel = direction * v_f > v_min
    k = int(np.count_nonzero(sel))
    if k < 10:
        raise DataError(
            f"step 1: only {k} samples move faster than v_min = {v_min:g} rad/s in direction "
            f"{direction:+d}; the square wave is too slow or too short"
        )
    phi = np.column_stack([a_f[sel], v_f[sel], s_f[sel]])
    theta = np.linalg.pinv(phi) @ u_f[sel]
    logger.debug("step 1 (%+d): theta = %s from %d samples", direction, theta, k)
    return Step1Result(float(theta[0]), float(theta[1]), float(theta[2]), k)


def breakaway_torque(u: np.ndarray, t: np.ndarray | None = None, t_start: float = 0.0) -> tuple[float, float]:
    """Step 2 (Appendix B.2): ``Fs = [max(u) min(u)]`` of the PI limit cycle.

    Returns the magnitudes ``(tau_s+, tau_s-)`` (B.2 returns ``min(u)`` with its sign).

    Args:
        u: control of the limit-cycle experiment [N m].
        t: sample times [s] (only to skip a transient with ``t_start``).
        t_start: ignore samples before this time [s].

    Raises:
        DataError: the log is empty after ``t_start``, contains NaN, or the control never
            changes sign (no limit cycle).
    """
    u = np.asarray(u, dtype=float).reshape(-1)
    if t is not None:
        u = u[np.asarray(t, dtype=float).reshape(-1) >= t_start]
    if u.size < 2:
        raise DataError("step 2: needs at least 2 samples of the limit cycle")
    if not np.all(np.isfinite(u)):
        raise DataError("step 2: column 'tau' contains NaN or infinite values")
    if not (u.max() > 0.0 > u.min()):
        raise DataError("step 2: the control never changes sign; the log holds no limit cycle")
    return float(u.max()), float(-u.min())


def stribeck_velocity(
    tau_c: float,
    tau_s: float,
    inertia: float,
    x: np.ndarray,
    u: np.ndarray,
    t: np.ndarray,
    direction: int = 1,
    tau_filter: float = 0.01,
    sigma2: float = 0.0,
    gamma_max: float = math.inf,
    v_max: float = math.inf,
) -> float:
    """Step 3 (Appendix B.3): the Stribeck velocity from (2.35)-(2.36).

    Args:
        tau_c: Coulomb level of this direction (magnitude) [N m].
        tau_s: static level of this direction (magnitude) [N m].
        inertia: J_a from step 1 [kg m^2].
        x: arm angle of the slow-sinusoid experiment [rad].
        u: control [N m].
        t: sample times [s].
        direction: +1 (samples with ``u > 0``) or -1 (``u < 0``).
        tau_filter: low-pass time constant for ``u``, ``v``, ``dv/dt`` [s] (0: raw, as B.3).
        sigma2: viscous coefficient subtracted from the friction (0: as (2.33)).
        gamma_max: keep ``1 < gamma < gamma_max`` (``inf``: as B.3).
        v_max: keep ``|v| < v_max`` [rad/s] (``inf``: as B.3); far above ``v_s``,
            ``ln(gamma)`` is noise divided by a vanishing exponential.

    Raises:
        ValueError: ``tau_s <= tau_c`` (the approximation needs ``tau_s > tau_c``).
        DataError: bad arrays, or fewer than 5 samples with ``gamma > 1``.
    """
    if not tau_s > tau_c:
        raise ValueError(f"step 3 needs tau_s > tau_c, got tau_s = {tau_s:g}, tau_c = {tau_c:g}")
    x, u, t = _arrays(x, u, t, 10, "step 3")
    T = float(np.mean(np.diff(t)))
    v, v_dot = _rates(x, T)
    if tau_filter > 0.0:
        u, v, v_dot = (tustin_lowpass(s, tau_filter, T) for s in (u, v, v_dot))
    sel = direction * u > 0.0
    sv = np.sign(v[sel])
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = (tau_s - tau_c) / ((u[sel] - inertia * v_dot[sel] - sigma2 * v[sel]) * sv - tau_c)
    keep = (gamma > 1.0) & (gamma < gamma_max) & (sv != 0.0) & (np.abs(v[sel]) < v_max)
    q = int(np.count_nonzero(keep))
    if q < 5:
        raise DataError(f"step 3: only {q} samples have gamma > 1; the sinusoid is too fast or too short")
    return _stribeck_velocity(gamma[keep], v[sel][keep])


def _stribeck_velocity(gamma: np.ndarray, v: np.ndarray) -> float:
    """B.3's least squares of (2.35), ``v^2 = v_s^2 ln(gamma)``: ``v_s^2 = (phi' v^2) / (phi' phi)``."""
    phi = np.log(gamma)
    theta = float(phi @ (v * v) / (phi @ phi))
    return math.sqrt(max(theta, 0.0))


@dataclass(frozen=True)
class SpeedPlateaus:
    """Steady-speed points of a closed-loop plateau log (the quasi-static data of (2.32)).

    Attributes:
        speed: mean speed of each plateau, the slope of a line fitted to the angle [rad/s].
        torque: mean control over each plateau (= the mean friction: ``J dv/dt`` averages out) [N m].
        residual: RMS deviation of the angle from that line, in encoder counts (large: stick-slip).
    """

    speed: np.ndarray  # [rad/s]
    torque: np.ndarray  # [N m]
    residual: np.ndarray  # [counts]


def speed_plateaus(
    x: np.ndarray, u: np.ndarray, t: np.ndarray, dwell: float, settle: float = 0.5
) -> SpeedPlateaus:
    """Cut a log of consecutive constant-speed plateaus of ``dwell`` s each into steady points.

    Each plateau's first ``settle`` s are skipped. The speed is the slope of a straight
    line fitted to the quantised angle (over ~1 s the count error is a few mrad, so the
    speed is exact to ~0.5 %, unlike a sample-to-sample difference); the torque is the
    mean control. The encoder count is the smallest non-zero step of ``x``.

    Raises:
        DataError: bad arrays, ``settle >= dwell``, or a plateau shorter than 10 samples.
    """
    x, u, t = _arrays(x, u, t, 10, "step 3")
    if not 0.0 <= settle < dwell:
        raise DataError(f"step 3: need 0 <= settle < dwell, got settle = {settle:g} s, dwell = {dwell:g} s")
    steps = np.abs(np.diff(x))
    steps = steps[steps > 0.0]
    count = float(steps.min()) if steps.size else 1.0
    n = int(math.floor((t[-1] - t[0]) / dwell + 1e-9))
    speed, torque, resid = [], [], []
    for j in range(n):
        sel = (t >= t[0] + j * dwell + settle) & (t < t[0] + (j + 1) * dwell)
        if np.count_nonzero(sel) < 10:
            raise DataError(f"step 3: plateau {j} has fewer than 10 samples; the log is too slow for dwell")
        p = np.polyfit(t[sel], x[sel], 1)
        speed.append(p[0])
        torque.append(float(np.mean(u[sel])))
        resid.append(float(np.sqrt(np.mean((x[sel] - np.polyval(p, t[sel])) ** 2)) / count))
    return SpeedPlateaus(np.array(speed), np.array(torque), np.array(resid))


def stribeck_velocity_plateaus(
    tau_c: float,
    tau_s: float,
    sigma2: float,
    plateaus: SpeedPlateaus,
    direction: int = 1,
    max_residual: float = 0.4,
    gamma_max: float = 5.0,
) -> float:
    """Step 3 on steady speeds: (2.36) with ``dv/dt = 0`` and the fit (2.35).

    ``gamma = (tau_s - tau_c) / (|F| - tau_c - sigma2 |v|)`` at each plateau whose speed
    has the sign ``direction`` and whose angle stayed within ``max_residual`` counts
    (RMS) of a straight line: a uniform motion through a floor quantiser leaves the
    sawtooth's ``1/sqrt(12) = 0.29`` counts, a plateau in stick-slip more, and it violates
    (2.32). Plateaus with ``gamma >= gamma_max`` are dropped too: there the Stribeck
    excess ``g(v) - tau_c`` is below ``(tau_s - tau_c) / gamma_max``, comparable with the
    error of step 1's ``tau_c``, and ``ln(gamma)`` is that error amplified.

    Raises:
        ValueError: ``tau_s <= tau_c``.
        DataError: fewer than 3 usable plateaus.
    """
    if not tau_s > tau_c:
        raise ValueError(f"step 3 needs tau_s > tau_c, got tau_s = {tau_s:g}, tau_c = {tau_c:g}")
    v = np.abs(plateaus.speed)
    sel = (direction * plateaus.speed > 0.0) & (plateaus.residual < max_residual)
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = (tau_s - tau_c) / (np.abs(plateaus.torque) - tau_c - sigma2 * v)
    keep = sel & (gamma > 1.0) & (gamma < gamma_max)
    q = int(np.count_nonzero(keep))
    if q < 3:
        raise DataError(
            f"step 3: only {q} steady plateaus with gamma > 1 in direction {direction:+d}; "
            "use more plateaus below the Stribeck velocity"
        )
    return _stribeck_velocity(gamma[keep], v[keep])


def bristle_stiffness(
    x: tuple[float, float], u: tuple[float, float], inertia: float, sigma2: float, zeta: float
) -> tuple[float, float]:
    """Step 4 (Appendix B.4): ``sigma0 = (u2 - u1) / (x2 - x1)`` and ``sigma1`` from (2.38).

    Args:
        x: two presliding positions [rad].
        u: the controls at those positions [N m].
        inertia: J_a [kg m^2].
        sigma2: viscous coefficient [N m s/rad].
        zeta: damping ratio of the linear model (2.37).

    Raises:
        DataError: the two positions coincide, or the slope is not positive.
    """
    dx = float(x[1]) - float(x[0])
    if dx == 0.0:
        raise DataError("step 4: the two presliding points have the same position")
    sigma0 = (float(u[1]) - float(u[0])) / dx
    if not sigma0 > 0.0:
        raise DataError(f"step 4: the presliding slope du/dx = {sigma0:g} is not positive")
    return sigma0, sigma1_from_zeta(sigma0, inertia, sigma2, zeta)


def sigma1_from_zeta(sigma0: float, inertia: float, sigma2: float, zeta: float) -> float:
    """(2.38): ``sigma1 = 2 zeta sqrt(sigma0 J_a) - sigma2`` [N m s/rad]."""
    return 2.0 * zeta * math.sqrt(sigma0 * inertia) - sigma2


def presliding_points(
    x: np.ndarray, u: np.ndarray, tau_s: float, fraction: float = 0.5
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The two points of step 4 from a rising-ramp log: encoder transitions with ``|u| < fraction tau_s``.

    A transition is where the count changes: the angle then equals the new count
    exactly, so quantisation does not bias the slope. Returns ``((x1, x2), (u1, u2))``,
    the first and last such transitions of the rising part of the ramp.

    Raises:
        DataError: fewer than two transitions in the window (ramp too small or encoder too coarse).
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    u = np.asarray(u, dtype=float).reshape(-1)
    idx = _enough_transitions(x, u, tau_s, fraction, 2)
    i1, i2 = int(idx[0]), int(idx[-1])
    # u[i] was applied over the sample in which the count changed: take the mean of both ends.
    u1 = 0.5 * (u[i1] + u[i1 - 1])
    u2 = 0.5 * (u[i2] + u[i2 - 1])
    return (float(x[i1]), float(x[i2])), (u1, u2)


def presliding_stiffness(x: np.ndarray, u: np.ndarray, tau_s: float, fraction: float = 0.5) -> float:
    """``sigma0`` from the rising branch of a slow ramp, with the curvature of (2.28) taken into account.

    At a slow rising ramp (``v -> 0+``, ``g(v) -> tau_s``, ``J dv/dt``, ``sigma1 dz/dt``
    and ``sigma2 v`` negligible) (2.28) gives ``dz/dx = 1 - sigma0 z / tau_s`` and
    ``u = sigma0 z``, so ``du/dx = sigma0 (1 - u / tau_s)``: the presliding curve bends
    over long before ``u`` reaches ``tau_s`` (at ``u = tau_s / 2`` the slope is half of
    ``sigma0``), which is why B.4's chord ``du/dx`` between two points underestimates
    ``sigma0`` (-11 % with the points at +-tau_s/2). Integrated,
    ``-tau_s ln(tau_s - u) = sigma0 x + const``: this returns the least-squares slope of
    ``-tau_s ln(tau_s - u)`` against ``x`` over the encoder transitions of the rising
    ramp with ``|u| < fraction tau_s`` (a transition carries the exact angle). B.4's
    chord is the special case of a straight presliding curve.

    Raises:
        DataError: fewer than three transitions in the window, or a non-positive slope.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    u = np.asarray(u, dtype=float).reshape(-1)
    idx = _enough_transitions(x, u, tau_s, fraction, 3)
    uu = 0.5 * (u[idx] + u[idx - 1])
    slope = float(np.polyfit(x[idx], -tau_s * np.log(tau_s - uu), 1)[0])
    if not slope > 0.0:
        raise DataError(f"step 4: the presliding slope is not positive ({slope:g})")
    return slope


def _rising_transitions(x: np.ndarray, u: np.ndarray, tau_s: float, fraction: float) -> np.ndarray:
    """Indices where the encoder count changes while ``u`` rises and ``|u| < fraction tau_s``."""
    rising = np.concatenate([[False], np.diff(u) > 0.0])
    change = np.concatenate([[False], np.diff(x) != 0.0])
    return np.flatnonzero(change & rising & (np.abs(u) < fraction * tau_s))


def _enough_transitions(x: np.ndarray, u: np.ndarray, tau_s: float, fraction: float, need: int) -> np.ndarray:
    """:func:`_rising_transitions`, or a DataError when there are fewer than ``need`` (2 or 3)."""
    idx = _rising_transitions(x, u, tau_s, fraction)
    if idx.size < need:
        word = {2: "two", 3: "three"}[need]
        raise DataError(
            f"step 4: {idx.size} encoder transitions with |u| < {fraction:g} tau_s on the rising ramp; "
            f"need {word} (ramp too small or encoder too coarse)"
        )
    return idx


def transitions(x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The encoder transitions of a quantised angle: times and the exact angles crossed.

    With the floor quantiser of :meth:`furuta_pin.friction.experiments.ArmPlant.quantise`
    the count changes when the angle crosses the *higher* of the two readings; the
    crossing happened within the sample before, so its time is taken mid-sample.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    t = np.asarray(t, dtype=float).reshape(-1)
    ch = np.flatnonzero(np.diff(x) != 0.0) + 1
    T = float(np.mean(np.diff(t)))
    return t[ch] - 0.5 * T, np.maximum(x[ch], x[ch - 1])


def fit_sigma1(
    x: np.ndarray,
    t: np.ndarray,
    torque: float,
    inertia: float,
    partial: LuGreParams,
    bounds: tuple[float, float] = (1e-3, 10.0),
    h: float = 1e-4,
) -> tuple[float, float]:
    """``sigma1`` and the damping ratio ``zeta`` of (2.37)-(2.38) from a presliding torque step.

    B.4 asks the user for ``zeta`` and applies (2.38), ``sigma1 = 2 zeta sqrt(sigma0 J_a) -
    sigma2``. ``zeta`` cannot be read off the overshoot of a measured step: (2.37) is the
    linearisation of LuGre at ``z = 0``, and the hysteresis of (2.28) adds a damping that
    grows with the amplitude (an overshoot fit gives zeta +15 % at a step of 0.05 tau_s
    and +75 % at 0.2 tau_s even with exact angles), while a step small enough to be
    linear moves the 1024-count encoder by one count. Here the whole LuGre model
    with the parameters of steps 1 to 4 (``partial``; its ``sigma1`` is ignored) is
    simulated under the same step for trial values of ``sigma1``, and the one whose
    angle passes the measured transitions (:func:`transitions`) closest, in least
    squares, is returned with ``zeta = (sigma1 + sigma2) / (2 sqrt(sigma0 J_a))``.

    Args:
        x: quantised arm angle of the step response [rad] (from rest, unloaded bristles).
        t: sample times [s].
        torque: the step's torque, applied from ``t[0]`` [N m].
        inertia: J_a [kg m^2].
        partial: LuGre parameters from steps 1 to 4.
        bounds: search interval for ``sigma1`` [N m s/rad].
        h: integration step of the trial simulations [s].

    Raises:
        DataError: fewer than three transitions (the step does not move the encoder).
    """
    from scipy.optimize import minimize_scalar

    from furuta_pin.friction.experiments import ArmPlant, simulate_arm

    tt, level = transitions(x, t)
    if tt.size < 3:
        raise DataError(f"step 4: the presliding step moves the encoder {tt.size} times; need three")
    t = np.asarray(t, dtype=float).reshape(-1)
    duration = float(t[-1] - t[0])

    def cost(sigma1: float) -> float:
        trial = dataclasses.replace(partial, sigma1=float(sigma1))
        sim = simulate_arm(ArmPlant(inertia, trial, ppr=0, ts=h, h=h), lambda _t, _x: torque, duration)
        return float(np.sum((np.interp(tt - t[0], sim.t, sim.theta_arm) - level) ** 2))

    res = minimize_scalar(cost, bounds=bounds, method="bounded", options={"xatol": 1e-4})
    sigma1 = float(res.x)
    s2 = partial.sigma2[0] if torque >= 0.0 else partial.sigma2[1]  # type: ignore[index]
    zeta = (sigma1 + s2) / (2.0 * math.sqrt(partial.sigma0 * inertia))
    logger.debug("step 4: sigma1 = %g (zeta %g) after %d trial simulations", sigma1, zeta, res.nfev)
    return sigma1, zeta


def damping_ratio(x: np.ndarray, t: np.ndarray, t_step: float = 0.0) -> float:
    """Damping ratio of (2.37) from the overshoot of a presliding step response.

    ``zeta = -ln(OS) / sqrt(pi^2 + ln(OS)^2)`` with ``OS = (peak - final) / (final - initial)``;
    ``final`` is the mean of the last fifth of the log.

    Raises:
        DataError: the response has no overshoot or does not move.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    t = np.asarray(t, dtype=float).reshape(-1)
    x0 = float(x[t < t_step][-1]) if np.any(t < t_step) else float(x[0])
    tail = x[int(0.8 * x.size) :]
    final = float(np.mean(tail))
    move = final - x0
    if move == 0.0:
        raise DataError("damping ratio: the step response does not move the encoder")
    peak = float(np.max(x * np.sign(move)) * np.sign(move))
    os_ = (peak - final) / move
    if not os_ > 0.0:
        raise DataError("damping ratio: the step response has no overshoot (zeta >= 1 or too coarse)")
    ln = math.log(os_)
    return -ln / math.sqrt(math.pi**2 + ln * ln)
