"""The smooth, switch-free controller of Acosta section 3.3.

    u = k1 sin(2 q1) + k2 cos(q1) dq1 + k3 dq2

with Acosta's ``q1`` the pendulum (``theta_pend``, 0 upright) and ``q2`` the arm.
Acosta reports it (from his ref. [8]) as a single static state feedback that
swings up and balances without any switch, with an "unsigned definite
damping-like term" ``k2 cos(q1) dq1``; its almost-global stability is an open
problem. The paper does not say in which input ``u`` is expressed; this module
reads it as the new input ``u_bar`` of the partially linearised model (2.18),
i.e. the arm acceleration [rad/s^2], which is how Acosta designs his other laws,
and computes the torque by collocated partial linearisation (:mod:`.pfl`).
``input="torque"`` takes ``u`` as the arm torque [N m] instead.

Linearised at the upright in (2.18) (``ddq1 = a0 q1 - b u_bar``, ``ddq2 = u_bar``),
the loop on ``(q1, dq1, dq2)`` has the characteristic polynomial
``s^3 + (b k2 - k3) s^2 + (2 b k1 - a0) s + a0 k3``, so (Routh) it is stable iff
``k3 > 0``, ``b k2 > k3``, ``2 b k1 > a0`` and ``(b k2 - k3)(2 b k1 - a0) > a0 k3``.
At the hanging position the same ``k1`` gives the pendulum the stiffness
``-a0 + 2 b k1 > 0``, i.e. makes the bottom unstable, which is what swings it up.
:meth:`SmoothController.check_upright` evaluates these conditions.

What Acosta claims: a single smooth law "to solve the whole problem, i.e. swing-up and
stabilization" without any switch, with almost-global stability unproven, and Fig. 7 an
experiment that swings up from the lower position and balances. Reproduced here on the
conservative ``acosta`` rig (1 ms, 15 N m) with the registry's gains
(:data:`furuta_pin.controllers.registry.SMOOTH_FACTORS`, found by a random search; about one
in four stable gain sets swings up); not on the textbook rig, whose 0.092 N m limit is far
below what the law asks for (``docs/simulation.md``).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import Kernel, njit
from furuta_pin.controllers.lumped import N_MODEL, model_block, model_terms, pinocchio_terms
from furuta_pin.controllers.pfl import affine_terms, arm_torque, upright_affine
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["SmoothController", "smooth_law", "smooth_torque"]

InputKind = Literal["acceleration", "torque"]


@njit
def smooth_torque(
    k1: float,
    k2: float,
    k3: float,
    torque_input: float,
    p: float,
    va: float,
    vp: float,
    m11: float,
    m12: float,
    m22: float,
    h1: float,
    h2: float,
) -> float:
    """``u = k1 sin 2q1 + k2 cos q1 dq1 + k3 dq2`` as the arm torque [N m] (module docstring).

    With ``torque_input`` nonzero ``u`` is the torque; otherwise it is the arm acceleration of
    (2.18) and the torque follows by collocated partial linearisation (:mod:`.pfl`).
    """
    u = k1 * math.sin(2.0 * p) + k2 * math.cos(p) * vp + k3 * va
    if torque_input != 0.0:
        return u
    alpha, beta = affine_terms(m12, m22, h2)
    return arm_torque(m11, m12, h1, alpha, beta, u)


@njit
def smooth_law(prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float) -> float:
    """The smooth law as a kernel: the model block (:mod:`.lumped`), then ``(k1, k2, k3, torque_input)``."""
    m11, m12, m22, h1, h2 = model_terms(prm, a, p, va, vp)[:5]
    g = prm[N_MODEL:]
    return smooth_torque(g[0], g[1], g[2], g[3], p, va, vp, m11, m12, m22, h1, h2)


class SmoothController(Controller):
    """``u = k1 sin 2q1 + k2 cos q1 dq1 + k3 dq2`` (Acosta section 3.3).

    Args:
        model: the plant model (for the torque map).
        k1: gain on ``sin 2 q1``.
        k2: gain on ``cos q1 dq1``.
        k3: gain on the arm rate ``dq2``.
        input: ``"acceleration"`` (u is the arm acceleration of (2.18)) or ``"torque"``.
        refusal: why these gains cannot swing up the rig of the run (``None``: they may);
            :meth:`prepare`, the run's check before its first sample, raises it.
    """

    name = "smooth"

    def __init__(
        self,
        model: FurutaModel,
        k1: float,
        k2: float,
        k3: float,
        input: InputKind = "acceleration",
        refusal: str | None = None,
    ) -> None:
        for nm, value in (("k1", k1), ("k2", k2), ("k3", k3)):
            if not math.isfinite(value):
                raise ControllerError(f"SmoothController '{nm}' must be finite, got {value!r}")
        if input not in ("acceleration", "torque"):
            raise ControllerError(
                f"SmoothController 'input' must be 'acceleration' or 'torque', got {input!r}"
            )
        self.model = model
        self.k1, self.k2, self.k3, self.input = k1, k2, k3, input
        self.refusal = refusal

    def prepare(self, x0: np.ndarray) -> None:
        """The run's check before its first sample: raises :attr:`refusal` if set.

        Raises:
            ControllerError: the gains cannot work on this rig (the message says why).
        """
        if self.refusal is not None:
            raise ControllerError(self.refusal)

    @staticmethod
    def acosta_constants(model: FurutaModel) -> tuple[float, float]:
        """``(a0, b)`` of (2.18) at the upright: ``ddq1 = a0 q1 - b u_bar`` linearised."""
        alpha_dq, beta0 = upright_affine(model)
        return alpha_dq, -beta0

    def check_upright(self) -> np.ndarray:
        """Eigenvalues of the loop linearised at the upright in (2.18), on ``(q1, dq1, dq2)``."""
        a0, b = self.acosta_constants(self.model)
        A = np.array(
            [
                [0.0, 1.0, 0.0],
                [a0 - 2.0 * b * self.k1, -b * self.k2, -b * self.k3],
                [2.0 * self.k1, self.k2, self.k3],
            ]
        )
        return np.linalg.eigvals(A)

    def command(self, x: np.ndarray) -> float:
        """``u`` in the chosen input."""
        q1, dq1, dq2 = float(x[1]), float(x[3]), float(x[2])
        return self.k1 * math.sin(2.0 * q1) + self.k2 * math.cos(q1) * dq1 + self.k3 * dq2

    def kernel(self) -> Kernel | None:
        """The law as a compiled kernel (:func:`smooth_law`); ``None`` when the closed form is not exact."""
        block = model_block(self.model)
        if block is None:
            return None
        gains = (self.k1, self.k2, self.k3, 1.0 if self.input == "torque" else 0.0)
        return Kernel(smooth_law, np.append(block, gains), (self.name, self.name), name=self.name)

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: :func:`smooth_torque` on Pinocchio's ``M`` and ``h``."""
        x = np.asarray(x, dtype=float)
        m11, m12, m22, h1, h2 = pinocchio_terms(self.model, x)[:5]
        torque = 1.0 if self.input == "torque" else 0.0
        return float(
            smooth_torque(
                self.k1,
                self.k2,
                self.k3,
                torque,
                float(x[1]),
                float(x[2]),
                float(x[3]),
                m11,
                m12,
                m22,
                h1,
                h2,
            )
        )
