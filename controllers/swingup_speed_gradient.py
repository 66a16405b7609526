"""Acosta-Gordillo speed-gradient swing-up, Acosta (3.1), on energy and arm momentum.

The objective ``Q = (gamma1 E)^2 / 2 + (gamma2 p2)^2 / 2`` combines the total
energy ``E`` (zero upright at rest, (2.21)) and the arm's conjugate momentum
``p2 = (M(q) dq)_arm`` (2.20), both invariants of the unforced system. Along the
plant, ``dE/dt = dtheta_arm tau`` (passivity) and ``dp2/dt = tau`` (2.26, the arm
angle is cyclic), so

    dQ/dt = tau (gamma1^2 E dtheta_arm + gamma2^2 p2),

and the finite-form speed-pseudogradient law (3.1)

    tau = -sat_{u_max}( k (gamma1^2 E dtheta_arm + gamma2^2 p2) )

makes ``dQ/dt <= 0`` (any saturation keeps the sign). The limit set
``{E = 0} and {p2 = 0}`` is the homoclinic orbit through the upright.

Extension (off by default): ``e_target`` replaces ``E`` by ``E - E_0`` in ``Q`` (and in the
law), a level slightly above the homoclinic one. The speed-gradient argument is unchanged
(``E_0`` is a constant), but the limit set becomes an orbit that passes *over* the upright
with a small pendulum rate instead of approaching it in infinite time; under a 10 ms
backward-difference rate the law with ``E_0 = 0`` stalls short of any catch window (see
``docs/simulation.md``). :meth:`SpeedGradientSwingUp.scaled` takes it as ``e_margin`` in
units of ``m1 g l1``.

Extension (off by default): ``rate_lag``. A backward-difference rate ``(q_k - q_{k-1}) / ts`` is
the rate at ``t_k - ts/2`` to second order, and ``E`` and ``p2`` computed from it lag the plant by
half a sample. The law then advances the measured rate by ``rate_lag`` along the model,
``v + rate_lag M(q)^-1 (tau_prev - h(q, v))`` with the torque it applied at the previous sample
(``tau_prev``; the first sample, or one after a gap in the law's samples, is not advanced), so
that ``E`` and ``p2`` are those at ``t_k`` to ``O(ts^2)``. On kasahara under its encoders and 5 ms
backward rates the uncompensated law stalls at ``E = -0.67 m1 g l1`` (15 s); with
``rate_lag = ts/2`` it catches (``tests/test_swingup_speed_gradient_lag.py``). Friction the model
does not carry is not in the prediction.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import N_MEM, Kernel, initial_memory, njit
from furuta_pin.controllers.lumped import N_MODEL, model_block, model_terms, pinocchio_terms
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.validate import require_number

__all__ = ["SpeedGradientSwingUp", "advanced_rates", "speed_gradient_law", "speed_gradient_torque"]

#: The law's memory after the shared slots (:mod:`.kernel`): the torque of the last sample [N m] and
#: its time [s] (``-inf`` before the first).
MEM_TAU_LAST, MEM_T_LAST = N_MEM, N_MEM + 1


def _fresh_memory() -> np.ndarray:
    """The law's memory after a reset: the shared slots, no sample yet."""
    return np.append(initial_memory(), (0.0, -math.inf))


@njit
def advanced_rates(
    mem: np.ndarray,
    t: float,
    lag: float,
    m11: float,
    m12: float,
    m22: float,
    h1: float,
    h2: float,
    va: float,
    vp: float,
) -> tuple[float, float]:
    """The rates advanced by ``lag`` [s] along ``M ddq = (tau_prev, 0) - h`` (the module docstring).

    Unchanged when ``lag`` is 0, before the first sample, or when the last sample is older than
    ``4 lag`` (two backward-difference periods: the law did not run at the previous sample).
    """
    t_last = mem[MEM_T_LAST]
    if not (lag > 0.0) or not (t_last > -math.inf) or t - t_last > 4.0 * lag:
        return va, vp
    r1 = mem[MEM_TAU_LAST] - h1
    r2 = -h2
    det = m11 * m22 - m12 * m12
    return va + lag * (m22 * r1 - m12 * r2) / det, vp + lag * (m11 * r2 - m12 * r1) / det


@njit
def speed_gradient_torque(
    k: float, gamma1: float, gamma2: float, u_max: float, e_target: float, E: float, p2: float, va: float
) -> float:
    """The law (3.1): ``-sat_{u_max}(k (gamma1^2 (E - E_0) dtheta_arm + gamma2^2 p2))`` [N m]."""
    s = gamma1 * gamma1 * (E - e_target) * va + gamma2 * gamma2 * p2
    u = -k * s
    return max(-u_max, min(u_max, u))


@njit
def speed_gradient_law(
    prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float
) -> float:
    """(3.1) as a kernel: the model block (:mod:`.lumped`), then ``(k, gamma1, gamma2, u_max, E_0, lag)``."""
    g = prm[N_MODEL:]
    m11, m12, m22, h1, h2, E, p2 = model_terms(prm, a, p, va, vp)
    if g[5] > 0.0:
        va, vp = advanced_rates(mem, t, g[5], m11, m12, m22, h1, h2, va, vp)
        E, p2 = model_terms(prm, a, p, va, vp)[5:7]
    u = speed_gradient_torque(g[0], g[1], g[2], g[3], g[4], E, p2, va)
    mem[MEM_TAU_LAST] = u
    mem[MEM_T_LAST] = t
    return u


class SpeedGradientSwingUp(Controller):
    """Speed-gradient swing-up on ``Q = (gamma1 E)^2/2 + (gamma2 p2)^2/2``.

    Args:
        model: the plant model (energy and momentum).
        k: gain [N m per unit of ``dQ/dt / tau``].
        gamma1: energy weight [1/J].
        gamma2: momentum weight [s/(kg m^2)].
        u_max: torque limit inside the law [N m] (``math.inf`` for none).
        e_target: the energy level ``E_0`` of the objective [J] (0: Acosta's (3.1)).
        rate_lag: the lag of the measured rates the law compensates [s] (0: none, Acosta's (3.1);
            ``ts / 2`` for backward-difference rates, the module docstring).
    """

    name = "swingup_speed_gradient"

    def __init__(
        self,
        model: FurutaModel,
        k: float = 1.0,
        gamma1: float = 1.0,
        gamma2: float = 1.0,
        u_max: float = math.inf,
        e_target: float = 0.0,
        rate_lag: float = 0.0,
    ) -> None:
        for nm, value in (("k", k), ("gamma1", gamma1), ("gamma2", gamma2)):
            require_number(f"SpeedGradientSwingUp '{nm}'", value, error=ControllerError)
        if not (u_max > 0):
            raise ControllerError(f"SpeedGradientSwingUp 'u_max' must be > 0, got {u_max!r}")
        if not math.isfinite(e_target):
            raise ControllerError(f"SpeedGradientSwingUp 'e_target' must be finite, got {e_target!r}")
        self.model = model
        self.k, self.gamma1, self.gamma2, self.u_max = k, gamma1, gamma2, u_max
        self.e_target = e_target
        if not (math.isfinite(rate_lag) and rate_lag >= 0.0):
            raise ControllerError(
                f"SpeedGradientSwingUp 'rate_lag' must be a finite number >= 0, got {rate_lag!r}"
            )
        self.rate_lag = float(rate_lag)
        self._mem = _fresh_memory()

    @classmethod
    def scaled(
        cls,
        model: FurutaModel,
        k: float = 2.0,
        momentum_weight: float = 0.5,
        u_max: float = math.inf,
        e_margin: float = 0.0,
        rate_lag: float = 0.0,
    ) -> SpeedGradientSwingUp:
        """Gains normalised by the rig: ``gamma1 = 1 / (2 m1 g l1)``, ``gamma2 = w / (M_11(0) w0)``.

        ``w0 = sqrt(m1 g l1 / M22)`` is the pendulum's natural frequency, from the model's
        potential energy and mass matrix (no rig field). ``k`` is then dimensionless: the
        torque is of the order of ``k * 2 m1 g l1`` (the pendulum's weight moment) when the arm
        moves at the pendulum's natural rate. ``e_margin`` sets ``E_0 = e_margin * m1 g l1``;
        ``rate_lag`` [s] as in the constructor.
        """
        e0 = float(-model.potential_energy(np.array([0.0, math.pi])))  # 2 m1 g l1
        M = model.mass_matrix(np.zeros(2))
        w0 = math.sqrt(0.5 * e0 / float(M[1, 1]))
        m11 = float(M[0, 0])
        gamma1 = 1.0 / e0
        gamma2 = momentum_weight / (m11 * w0)
        # gamma1^2 E dtheta_arm ~ w0 / e0, so the torque -k (...) is ~ k_user e0 with k = k_user e0^2 / w0.
        return cls(
            model,
            k=k * e0**2 / w0,
            gamma1=gamma1,
            gamma2=gamma2,
            u_max=u_max,
            e_target=e_margin * e0 / 2.0,
            rate_lag=rate_lag,
        )

    def objective(self, x: np.ndarray) -> float:
        """``Q(x)``."""
        q, v = x[:2], x[2:]
        E = self.model.energy(q, v)
        p2 = self.model.arm_momentum(q, v)
        return 0.5 * (self.gamma1 * (E - self.e_target)) ** 2 + 0.5 * (self.gamma2 * p2) ** 2

    def kernel(self) -> Kernel | None:
        """(3.1) as a compiled kernel (:func:`speed_gradient_law`); ``None`` when the closed form is not exact."""
        block = model_block(self.model)
        if block is None:
            return None
        gains = (self.k, self.gamma1, self.gamma2, self.u_max, self.e_target, self.rate_lag)
        return Kernel(
            speed_gradient_law,
            np.append(block, gains),
            (self.name, self.name),
            name=self.name,
            restore=self._restore,
            memory=self._mem.copy(),
            fresh=_fresh_memory(),
        )

    def reset(self) -> None:
        """Forget the last sample's torque."""
        self._mem = _fresh_memory()

    def _restore(self, mem: np.ndarray) -> None:
        """Take the last sample's torque and time from a kernel memory vector."""
        self._mem[MEM_TAU_LAST : MEM_T_LAST + 1] = mem[MEM_TAU_LAST : MEM_T_LAST + 1]

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: (3.1) on Pinocchio's energy and arm momentum (rates advanced by ``rate_lag``)."""
        x = np.asarray(x, dtype=float)
        m11, m12, m22, h1, h2, E, p2 = pinocchio_terms(self.model, x)
        va = float(x[2])
        if self.rate_lag > 0.0:
            va, vp = advanced_rates(
                self._mem, float(t), self.rate_lag, m11, m12, m22, h1, h2, va, float(x[3])
            )
            E, p2 = pinocchio_terms(self.model, np.array((x[0], x[1], va, vp)))[5:7]
        u = float(
            speed_gradient_torque(self.k, self.gamma1, self.gamma2, self.u_max, self.e_target, E, p2, va)
        )
        self._mem[MEM_TAU_LAST] = u
        self._mem[MEM_T_LAST] = float(t)
        return u
