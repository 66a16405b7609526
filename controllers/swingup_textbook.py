"""The textbook energy swing-up (15.10) of Hernández-Guzmán, from Fantoni and Lozano, chapter 6.

    tau = (-(k_w / det M) F - k_th theta_0 - k_d dtheta_0) / (k_E E + (k_w / det M) (J1 + m1 l1^2))

with ``E`` the total energy (zero upright at rest) and ``F`` as printed under
(15.10). It makes the Lyapunov function (15.12)

    V = k_E E^2 / 2 + k_w dtheta_0^2 / 2 + k_th theta_0^2 / 2

decrease as ``dV/dt = -k_d dtheta_0^2`` along the continuous-time closed loop of
the model (15.9): with ``dE/dt = dtheta_0 tau``, ``det(M) ddtheta_0 = (J1 + m1 l1^2) tau + F``
and the law above, ``dV/dt = dtheta_0 (k_E E tau + k_w ddtheta_0 + k_th theta_0) = -k_d dtheta_0^2``.

Notes on the printed text (see ``docs/simulation.md``):

* (15.10) prints ``det(dM(q)/dt)`` ; the derivation needs ``det M(q)``, and the C++
  listing of section 15.10 computes exactly ``det_d = det M(q)``:
  ``(I0 + m1 l1^2 s^2)(J1 + m1 l1^2) + J1 m1 L0^2 + m1^2 l1^2 L0^2 s^2``;
* the C++ listing's denominator reads ``det_d*ke + E + kw*(J1+m1*l1c)`` where
  (15.10) multiplied by ``det M`` gives ``det_d*ke*E + ...``; this module implements
  the equation;
* the C++ listing's energy has ``0.5 * m1 L0 l1 cos(theta1) theta0p theta1p`` (inside
  the ``0.5 * (...)``), half the cross term ``M12 dtheta_0 dtheta_1`` of
  ``dq^T M dq / 2``; this module uses the correct energy;
* the experiment of section 15.7 multiplies the computed torque by 5.8
  (``#define K 5.8``); ``output_factor`` reproduces that.

``form="printed"`` evaluates ``E``, ``F`` and ``det M`` in closed form with the
rig's Table 15.1 parameters (the law as printed, derived for the planar model
(15.9)). ``form="model"`` takes them from the Pinocchio model (``F = det(M) *
ddtheta_0`` at zero torque), which is the same law for the planar model and the
exact Lyapunov redesign for the physical one.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import Kernel, njit
from furuta_pin.controllers.scales import RigScales
from furuta_pin.errors import ControllerError
from furuta_pin.model.closed_form.hernandez_guzman import TextbookParams
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.validate import require_number

__all__ = [
    "TextbookGains",
    "TextbookSwingUp",
    "lyapunov_V",
    "printed_terms",
    "textbook_law",
    "textbook_torque",
]

logger = logging.getLogger(__name__)

Form = Literal["printed", "model"]


@dataclass(frozen=True)
class TextbookGains:
    """Gains of (15.10).

    Attributes:
        kE: energy gain ``K_E`` [1/(J^2 s)... as in the book, unitless in practice].
        kw: arm-velocity gain ``k_omega``.
        kd: arm-velocity damping ``k_delta``.
        kth: arm-position gain ``k_theta``.
        output_factor: the torque is multiplied by this (5.8 in the experiment, section 15.7).
    """

    kE: float = 1900.0  # Fig. 15.8
    kw: float = 1.0
    kd: float = 3.0
    kth: float = 3.0
    output_factor: float = 1.0

    def __post_init__(self) -> None:
        for name in ("kE", "kw", "kd", "kth", "output_factor"):
            require_number(f"TextbookGains field '{name}'", getattr(self, name), error=ControllerError)

    @classmethod
    def fig_15_8(cls) -> TextbookGains:
        """The simulation of Fig. 15.8: K_E = 1900, k_w = 1, k_d = 3, k_th = 3."""
        return cls(1900.0, 1.0, 3.0, 3.0, 1.0)

    @classmethod
    def experiment_15_7(cls) -> TextbookGains:
        """The experiment of section 15.7 / the C++ listing: K_E = 480, k_th = 17, factor 5.8."""
        return cls(480.0, 1.0, 3.0, 17.0, 5.8)

    def scaled(self, reference: RigScales, scales: RigScales) -> TextbookGains:
        """These gains, tuned on the ``reference`` rig, carried to another rig in its units.

        Divided by ``k_w``, (15.10) reads ``tau = f (-F/det M - (k_th/k_w) theta_0 - (k_d/k_w)
        dtheta_0) / ((k_E/k_w) E + M22/det M)``: ``F/det M`` is an acceleration (units
        ``w0^2``), ``det M / M22`` the arm's effective inertia ``I`` (hanging), ``E`` an energy
        (``m1 g l1``). Keeping every term's size relative to the others, and the torque relative
        to the rig's torque unit ``tau_u`` (:attr:`RigScales.torque`):

        ``k_th ~ w0^2``, ``k_d ~ w0``, ``k_E ~ 1 / (I m1 g l1)``, ``f ~ tau_u / (I w0^2)``.

        On the reference rig itself every ratio is 1 and the gains are unchanged.
        """
        rw = scales.w0 / reference.w0
        ri = (reference.arm_inertia_down * reference.mgl) / (scales.arm_inertia_down * scales.mgl)
        rf = (scales.torque / (scales.arm_inertia_down * scales.w0**2)) / (
            reference.torque / (reference.arm_inertia_down * reference.w0**2)
        )
        return TextbookGains(
            kE=self.kE * ri,
            kw=self.kw,
            kd=self.kd * rw,
            kth=self.kth * rw**2,
            output_factor=self.output_factor * rf,
        )


def lyapunov_V(gains: TextbookGains, energy: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The Lyapunov function (15.12) for energies ``energy`` (N,) and states ``x`` (N, 4)."""
    x = np.atleast_2d(x)
    return (
        0.5 * gains.kE * np.asarray(energy) ** 2
        + 0.5 * gains.kw * x[:, 2] ** 2
        + 0.5 * gains.kth * x[:, 0] ** 2
    )


@njit
def printed_terms(
    I0: float, L0: float, m1: float, l1: float, J1: float, g: float, th1: float, dth0: float, dth1: float
) -> tuple[float, float, float, float]:
    """``(E, F, det M, J1 + m1 l1^2)`` of (15.9)-(15.10) in closed form on the Table 15.1 parameters."""
    s = math.sin(th1)
    c = math.cos(th1)
    s2 = math.sin(2.0 * th1)
    m22 = J1 + m1 * l1 * l1
    m11 = I0 + m1 * (L0 * L0 + l1 * l1 * s * s)
    m12 = m1 * l1 * L0 * c
    det = m11 * m22 - m12 * m12
    E = 0.5 * (m11 * dth0 * dth0 + 2.0 * m12 * dth0 * dth1 + m22 * dth1 * dth1) + m1 * g * l1 * (c - 1.0)
    F = (
        -m22 * m1 * l1 * l1 * dth1 * dth0 * s2
        - 0.5 * m1 * m1 * l1 * l1 * l1 * L0 * dth0 * dth0 * c * s2
        - m1 * m1 * l1 * l1 * L0 * g * c * s
        + m22 * m1 * l1 * L0 * dth1 * dth1 * s
    )
    return E, F, det, m22


@njit
def textbook_torque(
    kE: float,
    kw: float,
    kd: float,
    kth: float,
    factor: float,
    E: float,
    F: float,
    det: float,
    m22: float,
    th0: float,
    dth0: float,
) -> tuple[float, float]:
    """The torque of (15.10) times the output factor [N m], and the denominator of (15.10).

    The torque is ``nan`` when the denominator ``k_E E + k_w m22 / det M`` is ``<= 0`` (the law is
    singular there).
    """
    num = -(kw / det) * F - kth * th0 - kd * dth0
    den = kE * E + (kw / det) * m22
    if not den > 0.0:
        return math.nan, den
    return factor * num / den, den


@njit
def textbook_law(
    prm: np.ndarray,
    mem: np.ndarray,
    t: float,
    a: float,
    p: float,
    va: float,
    vp: float,  # noqa: ARG001 - the kernel signature
) -> float:
    """(15.10), printed form, clipped at ``u_max``; ``prm = (kE, kw, kd, kth, output_factor, I0, L0, m1, l1, J1, g, u_max)``."""
    E, F, det, m22 = printed_terms(prm[5], prm[6], prm[7], prm[8], prm[9], prm[10], p, va, vp)
    u = textbook_torque(prm[0], prm[1], prm[2], prm[3], prm[4], E, F, det, m22, a, va)[0]
    return max(-prm[11], min(prm[11], u)) if not math.isnan(u) else u


class TextbookSwingUp(Controller):
    """The swing-up law (15.10).

    Args:
        params: the (15.9) parameters used by the law.
        gains: ``K_E, k_w, k_d, k_th`` and the output factor.
        model: the Pinocchio model, required for ``form="model"``.
        form: ``"printed"`` (closed form) or ``"model"`` (Pinocchio's E, F, det M).
        u_max: the law's own torque limit [N m] (``math.inf``: none, as printed); a rig without a
            limit needs one, else the output factor drives it far past any torque the law was tuned at.
    """

    name = "swingup_textbook"

    def __init__(
        self,
        params: TextbookParams,
        gains: TextbookGains | None = None,
        model: FurutaModel | None = None,
        form: Form = "printed",
        u_max: float = math.inf,
    ) -> None:
        if not u_max > 0:
            raise ControllerError(f"TextbookSwingUp 'u_max' must be > 0 N m (inf for none), got {u_max!r}")
        self.u_max = float(u_max)
        if form not in ("printed", "model"):
            raise ControllerError(f"TextbookSwingUp 'form' must be 'printed' or 'model', got {form!r}")
        if form == "model" and model is None:
            raise ControllerError("TextbookSwingUp form='model' needs a model")
        self.p = params
        self.gains = gains or TextbookGains()
        self.model = model
        self.form = form

    @classmethod
    def from_model(
        cls,
        model: FurutaModel,
        gains: TextbookGains | None = None,
        form: Form = "printed",
        u_max: float = math.inf,
    ) -> TextbookSwingUp:
        """The law for a model built from a rig (the rig's parameters feed the closed form)."""
        if model.rig is None:
            if form == "printed":
                raise ControllerError(
                    "TextbookSwingUp form='printed' needs the rig's parameters; this model has no rig "
                    "(use form='model')"
                )
            p = TextbookParams(I0=1.0, L0=1.0, m1=1.0, l1=1.0, J1=0.0)  # unused by form='model'
        else:
            p = TextbookParams.from_rig(model.rig)
        return cls(p, gains, model=model, form=form, u_max=u_max)

    # --------------------------------------------------------------- pieces
    def terms(self, x: np.ndarray) -> tuple[float, float, float, float]:
        """``(E, F, det M, J1 + m1 l1^2)`` at the state ``x``."""
        th0, th1, dth0, dth1 = (float(v) for v in x)
        if self.form == "model":
            m = self.model
            assert m is not None
            q, v = np.array([th0, th1]), np.array([dth0, dth1])
            M = m.mass_matrix(q)
            det = float(np.linalg.det(M))
            acc = m.aba(q, v, np.zeros(2))
            return m.energy(q, v), det * float(acc[0]), det, float(M[1, 1])
        p = self.p
        return printed_terms(p.I0, p.L0, p.m1, p.l1, p.J1, p.g, th1, dth0, dth1)

    def law(self, x: np.ndarray) -> float:
        """The torque of (15.10) times the output factor [N m], clipped at ``u_max``."""
        g = self.gains
        E, F, det, m22 = self.terms(x)
        u, den = textbook_torque(
            g.kE, g.kw, g.kd, g.kth, g.output_factor, E, F, det, m22, float(x[0]), float(x[2])
        )
        if math.isnan(u):
            # k_w / k_E too small for this energy: (15.10) is singular. Report, do not divide.
            raise ControllerError(
                f"(15.10) denominator k_E E + k_w (J1 + m1 l1^2) / det M = {den:.4g} <= 0 at x = "
                f"[{', '.join(f'{float(v):.4g}' for v in x)}]; "
                "increase k_w / k_E"
            )
        return float(max(-self.u_max, min(self.u_max, u)))

    def kernel(self) -> Kernel | None:
        """The printed form of (15.10) as a compiled kernel (:func:`textbook_law`); ``None`` for ``form="model"``."""
        if self.form != "printed":
            return None
        g, p = self.gains, self.p
        prm = (g.kE, g.kw, g.kd, g.kth, g.output_factor, p.I0, p.L0, p.m1, p.l1, p.J1, p.g, self.u_max)
        return Kernel(textbook_law, np.array(prm), (self.name, self.name), name=self.name)

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m] for the measured state."""
        return self.law(x)
