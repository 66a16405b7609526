"""Linear models of the Furuta pendulum: linearisation, structure, sampled cost and margins.

``xdot = f(x, u)`` with ``x = (q, v)`` and ``u`` the arm torque, linearised as
``A = df/dx``, ``B = df/du`` at an equilibrium (the upright ``x = 0`` or the
hanging ``x = (0, pi, 0, 0)``), in the package's state order
``(theta_arm, theta_pend, dtheta_arm, dtheta_pend)``. Compare the textbook's
(15.18), which orders its state ``(theta_0, dtheta_0, theta_1, dtheta_1)``:
:func:`to_textbook_order` / :func:`from_textbook_order` permute states and gains.

Besides the Jacobians this module holds what is *derived* from ``(A, B)`` alone,
so that every rig (a preset or any URDF) gets the same analysis:

* the controllability matrix and test (Hernandez-Guzman section 15.4);
* the flat output ``y = z1 + h z3`` and the derivative chain (15.19);
* the transfer functions (15.20), (15.22), (15.23) and the loop ``G(s)`` of
  section 15.6, as python-control objects;
* the exact (Van Loan) sampling of a continuous quadratic cost and the
  discrete LQR on it, which is what MATLAB's ``lqrd`` does (Kasahara 3.2);
* the sampling-period bound (15.27)-(15.31) (Table 15.4) and loop margins.

Sign conventions: ``u`` is the arm torque [N m], positive in the positive
``theta_arm`` direction; state feedback is ``u = -K x``; the loop used for
margins is broken at the plant input, ``L = K (sI - A)^-1 B``, so the closed
loop is ``1 + L = 0`` (negative feedback).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

from furuta_pin.errors import DesignError
from furuta_pin.model.dynamics import FurutaModel

__all__ = [
    "HANGING",
    "UPRIGHT",
    "FlatConstants",
    "Margins",
    "SampledCost",
    "SamplingLimit",
    "TEXTBOOK_PERMUTATION",
    "check_controllable",
    "check_weights",
    "controllability_matrix",
    "delayed_phase_margin",
    "discrete_loop_margins",
    "discretise_cost",
    "dlqr_gain",
    "flat_closed_loop_tf",
    "flat_constants",
    "flat_coordinates",
    "flat_inner_loop_tf",
    "flat_loop_tf",
    "flat_output",
    "flat_output_system",
    "flat_plant_tf",
    "from_kasahara_gain",
    "from_textbook_order",
    "is_controllable",
    "linearise",
    "loop_margins",
    "lqr_gain",
    "lqrd",
    "sampling_limit",
    "to_textbook_order",
    "unstable_pole",
    "zoh",
]

logger = logging.getLogger(__name__)


def _frozen(values: list[float]) -> np.ndarray:
    """A read-only array: a shared default that no caller can change."""
    a = np.array(values, dtype=float)
    a.flags.writeable = False
    return a


#: the upright equilibrium (read-only; copy it to modify)
UPRIGHT = _frozen([0.0, 0.0, 0.0, 0.0])
#: the hanging equilibrium (read-only)
HANGING = _frozen([0.0, np.pi, 0.0, 0.0])

#: package ``(theta_arm, theta_pend, dtheta_arm, dtheta_pend)`` <-> textbook
#: ``(theta_0, dtheta_0, theta_1, dtheta_1)`` of (15.13); the permutation is an involution.
TEXTBOOK_PERMUTATION = (0, 2, 1, 3)


def linearise(
    model: FurutaModel, x_eq: np.ndarray = UPRIGHT, u_eq: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``(A, B)`` of the state equation at ``(x_eq, u_eq)``.

    Args:
        model: the dynamics.
        x_eq: the operating state, package order.
        u_eq: the operating arm torque [N m].

    Returns:
        ``A`` (4 x 4) and ``B`` (4 x 1).
    """
    x_eq = np.asarray(x_eq, dtype=float)
    dq, dv, minv = model.aba_derivatives(x_eq[:2], x_eq[2:], np.array([u_eq, 0.0]))
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:, :2] = dq
    A[2:, 2:] = dv
    B = np.zeros((4, 1))
    B[2:, 0] = minv[:, 0]
    return A, B


# ------------------------------------------------------------------ orderings
def to_textbook_order(v: np.ndarray) -> np.ndarray:
    """A state, gain (last axis of length 4) or ``A`` matrix, package -> textbook (15.13) order.

    A gain row permutes like a state: the textbook's ``K = (k1, k2, k3, k4)`` of
    (15.21) is ``K_pkg = (k1, k3, k2, k4)`` in the package order. A square
    ``(4, 4)`` matrix is permuted on both axes (``P A P``).
    """
    v = np.asarray(v, dtype=float)
    p = list(TEXTBOOK_PERMUTATION)
    if v.shape == (4, 4):
        return v[np.ix_(p, p)]
    if v.shape[-1:] == (4,):
        return v[..., p]
    if v.shape[:1] == (4,):
        return v[p, ...]
    raise DesignError(f"expected a 4-vector, a (4, m) input matrix or a (4, 4) matrix, got shape {v.shape}")


def from_textbook_order(v: np.ndarray) -> np.ndarray:
    """Textbook (15.13) order -> package order (the same permutation, an involution)."""
    return to_textbook_order(v)


def from_kasahara_gain(K: np.ndarray) -> np.ndarray:
    """Kasahara's gain ``(K1..K4)`` on ``(theta, dtheta, phi - pi, dphi)`` -> the package's gain.

    Kasahara (19), (22): ``x = (theta, dtheta, phi - pi, dphi)`` about the upright
    ``phi = pi`` with ``phi = pi - theta_pend``, so ``x = (theta_arm, dtheta_arm,
    -theta_pend, -dtheta_pend)`` and ``K_pkg = (K1, -K3, K2, -K4)``.
    """
    K = np.asarray(K, dtype=float).reshape(4)
    return np.array([K[0], -K[2], K[1], -K[3]])


# ------------------------------------------------------------ controllability
def controllability_matrix(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``C_o = [B, AB, A^2 B, ..., A^(n-1) B]`` (Hernandez-Guzman section 15.4)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    cols = [B]
    for _ in range(A.shape[0] - 1):
        cols.append(A @ cols[-1])
    return np.hstack(cols)


def _pbh_residuals(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Smallest singular value of ``[A - lambda I, B]`` over the eigenvalues, relative to ``|[A B]|``."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    scale = max(np.linalg.norm(np.hstack((A, B)), 2), 1e-300)
    out = []
    for lam in np.linalg.eigvals(A):
        M = np.hstack((A - lam * np.eye(A.shape[0]), B))
        out.append(np.linalg.svd(M, compute_uv=False)[-1] / scale)
    return np.array(out)


def is_controllable(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> bool:
    """Whether ``(A, B)`` is controllable, by the Popov-Belevitch-Hautus rank test.

    The PBH test is used rather than ``rank(C_o)``: the columns of ``C_o`` grow like
    ``|A|^k`` and a plain rank would need a scale-dependent threshold.
    """
    return bool(np.all(_pbh_residuals(A, B) > rtol))


def check_controllable(A: np.ndarray, B: np.ndarray, what: str = "the linearisation") -> None:
    """Raise :class:`DesignError` unless ``(A, B)`` is controllable.

    Raises:
        DesignError: naming the uncontrollable eigenvalues.
    """
    res = _pbh_residuals(A, B)
    if np.all(res > 1e-9):
        return
    lam = np.linalg.eigvals(np.asarray(A, dtype=float))[res <= 1e-9]
    raise DesignError(
        f"{what} is not controllable from the arm torque: the mode(s) "
        f"{', '.join(f'{z:.6g}' for z in lam)} cannot be moved (PBH test)"
    )


# ------------------------------------------------------------------- flatness
@dataclass(frozen=True)
class FlatConstants:
    """The constants of section 15.4 read off a linearisation ``(A, B)``.

    In the package order the non-trivial entries of (15.18) are
    ``A[2, 1] = a``, ``A[3, 1] = b``, ``B[2] = c``, ``B[3] = d``.
    """

    a: float  # [1/s^2] d(ddtheta_arm)/d(theta_pend)
    b: float  # [1/s^2] d(ddtheta_pend)/d(theta_pend); sqrt(b) is the unstable pole when b > 0
    c: float  # [1/(kg m^2)] d(ddtheta_arm)/d(torque)
    d: float  # [1/(kg m^2)] d(ddtheta_pend)/d(torque)

    def __post_init__(self) -> None:
        for name in ("a", "b", "c", "d"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise DesignError(f"flatness constant '{name}' must be finite, got {value!r}")
        if self.d == 0.0:
            raise DesignError("flatness constant 'd' is 0: the pendulum is not coupled to the arm torque")
        if self.a + self.b * self.h == 0.0:
            raise DesignError("a + b h = 0: the flat output does not reach the pendulum (not controllable)")

    @property
    def h(self) -> float:
        """``h`` of the flat output ``y = z1 + h z3``: ``h = -c / d = (J1 + m1 l1^2) / (m1 l1 L0)`` [-]."""
        return -self.c / self.d

    @property
    def gain(self) -> float:
        """``d (a + b h)``, the gain of (15.20) [1/(kg m^2 s^2)]; negative for the textbook rig."""
        return self.d * (self.a + self.b * self.h)


def flat_constants(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> FlatConstants:
    """The constants ``a, b, c, d`` of section 15.4 from a linearisation (package order).

    Raises:
        DesignError: ``(A, B)`` lacks the structure of (15.18) (e.g. friction
            terms in ``A``, or a dependence on the arm angle).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1)
    if A.shape != (4, 4) or B.shape != (4,):
        raise DesignError(f"expected A (4, 4) and B (4,), got {A.shape} and {B.shape}")
    expected = np.zeros((4, 4))
    expected[:2, 2:] = np.eye(2)
    expected[2:, 1] = A[2:, 1]
    scale = max(np.abs(A).max(), 1.0)
    if np.abs(A - expected).max() > rtol * scale or np.abs(B[:2]).max() > rtol * np.abs(B).max():
        raise DesignError(
            "the linearisation does not have the structure of (15.18) "
            "(only A[2,1], A[3,1], B[2], B[3] may be non-trivial); the flatness design does not apply"
        )
    return FlatConstants(a=float(A[2, 1]), b=float(A[3, 1]), c=float(B[2]), d=float(B[3]))


def flat_output(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The flat output row ``C_y`` with ``y = C_y z``, from the last row of ``C_o^-1``.

    Proposition 8.1 of the textbook (section 15.4): ``y = k e_n^T C_o^-1 z``. The
    free constant ``k`` is chosen so that the arm angle has coefficient 1, which
    gives ``C_y = (1, h, 0, 0)`` in the package order, i.e. ``y = z1 + h z3``.

    Raises:
        DesignError: not controllable, or the arm angle does not enter ``y``.
    """
    check_controllable(A, B)
    row = np.linalg.solve(controllability_matrix(A, B).T, np.eye(A.shape[0])[:, -1])
    if abs(row[0]) < 1e-12 * np.abs(row).max():
        raise DesignError("the flat output has no arm-angle component; cannot normalise it")
    out: np.ndarray = row / row[0]
    return out


def flat_coordinates(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The matrix ``T`` with ``(y, y', y'', y''') = T z``, the derivative chain (15.19).

    Rows are ``C_y A^k``. For the structure of (15.18) they are, in the package
    order, ``(1, h, 0, 0)``, ``(0, 0, 1, h)``, ``(0, a + b h, 0, 0)`` and
    ``(0, 0, 0, a + b h)``; and ``y'''' = b y'' + d (a + b h) u``.
    """
    A = np.asarray(A, dtype=float)
    c = flat_output(A, B)
    rows = [c]
    for _ in range(A.shape[0] - 1):
        rows.append(rows[-1] @ A)
    return np.vstack(rows)


def flat_output_system(A: np.ndarray, B: np.ndarray) -> control.StateSpace:
    """The state-space system from the arm torque to the flat output ``y``."""
    c = flat_output(A, B)
    return control.ss(np.asarray(A, float), np.asarray(B, float).reshape(-1, 1), c.reshape(1, -1), 0.0)


def flat_plant_tf(fc: FlatConstants) -> control.TransferFunction:
    """(15.20): ``Y(s) / tau(s) = d (a + b h) / (s^2 (s^2 - b))``."""
    return control.tf([fc.gain], [1.0, 0.0, -fc.b, 0.0, 0.0])


def flat_inner_loop_tf(fc: FlatConstants, kv: float, beta: float) -> control.TransferFunction:
    """(15.23): ``F(s) = beta D / (s^2 - D kv s - (b + beta D))`` with ``D = d (a + b h)``."""
    D = fc.gain
    return control.tf([beta * D], [1.0, -D * kv, -(fc.b + beta * D)])


def flat_closed_loop_tf(
    fc: FlatConstants, kv: float, beta: float, kd: float, kp: float
) -> control.TransferFunction:
    """(15.22): ``Y/Y_d = beta D / (s^4 - D kv s^3 - (b + beta D) s^2 - kd beta D s - kp beta D)``."""
    D = fc.gain
    return control.tf([beta * D], [1.0, -D * kv, -(fc.b + beta * D), -kd * beta * D, -kp * beta * D])


def flat_loop_tf(fc: FlatConstants, kv: float, beta: float, kd: float, kp: float) -> control.TransferFunction:
    """The open loop of section 15.6 (Fig. 8.9): ``G(s) = -D (kv s^3 + beta s^2 + beta kd s + beta kp) / (s^2 (s^2 - b))``.

    ``1 + G = 0`` is the characteristic equation of (15.22), and ``G`` equals the
    loop ``K (sI - A)^-1 B`` broken at the plant input with ``K`` from (15.25).
    """
    D = fc.gain
    return control.tf([-D * kv, -D * beta, -D * beta * kd, -D * beta * kp], [1.0, 0.0, -fc.b, 0.0, 0.0])


# ----------------------------------------------------------- weights and LQR
def _as_matrix(name: str, value: np.ndarray | float, n: int) -> np.ndarray:
    M = np.atleast_2d(np.asarray(value, dtype=float))
    if M.shape == (1, n) and n > 1:
        M = np.diag(M[0])
    if M.shape != (n, n):
        raise DesignError(
            f"weight {name} must be {n} x {n} (or its {n} diagonal entries), got shape {M.shape}"
        )
    if not np.all(np.isfinite(M)):
        raise DesignError(f"weight {name} must be finite, got {M.tolist()}")
    if np.abs(M - M.T).max() > 1e-12 * max(np.abs(M).max(), 1.0):
        raise DesignError(f"weight {name} must be symmetric, got {M.tolist()}")
    out: np.ndarray = 0.5 * (M + M.T)
    return out


def check_weights(Q: np.ndarray, R: np.ndarray | float, n: int, m: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Validate LQR weights: ``Q`` (n x n, or its diagonal) symmetric PSD, ``R`` (m x m) symmetric PD.

    Returns:
        ``(Q, R)`` as symmetric float matrices.

    Raises:
        DesignError: wrong size, not finite, not symmetric, ``Q`` not PSD or ``R`` not PD.
    """
    Qm = _as_matrix("Q", Q, n)
    Rm = _as_matrix("R", R, m)
    qmin = float(np.linalg.eigvalsh(Qm).min())
    if qmin < -1e-12 * max(np.abs(Qm).max(), 1.0):
        raise DesignError(f"weight Q must be positive semi-definite; its smallest eigenvalue is {qmin:.6g}")
    rmin = float(np.linalg.eigvalsh(Rm).min())
    if rmin <= 0.0:
        raise DesignError(f"weight R must be positive definite; its smallest eigenvalue is {rmin:.6g}")
    return Qm, Rm


def _check_ts(ts: float) -> float:
    if not (isinstance(ts, (int, float)) and math.isfinite(ts) and ts > 0.0):
        raise DesignError(f"sample period ts must be a finite number > 0 [s], got {ts!r}")
    return float(ts)


def lqr_gain(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous LQR: minimise ``int x'Qx + u'Ru dt`` for ``xdot = Ax + Bu``; returns ``(K, X)``.

    Raises:
        DesignError: bad weights, not controllable, or no stabilising Riccati solution.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    Qm, Rm = check_weights(Q, R, A.shape[0], B.shape[1])
    check_controllable(A, B)
    try:
        X = sla.solve_continuous_are(A, B, Qm, Rm)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"the continuous Riccati equation has no stabilising solution ({exc}); is (A, Q) detectable?"
        ) from None
    return np.linalg.solve(Rm, B.T @ X), X


def zoh(A: np.ndarray, B: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``(Ad, Bd) = (e^{A ts}, int_0^ts e^{A t} dt B)``."""
    ts = _check_ts(ts)
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = sla.expm(M * ts)
    return E[:n, :n], E[:n, n:]


def dlqr_gain(
    Ad: np.ndarray, Bd: np.ndarray, Q: np.ndarray, R: np.ndarray | float, N: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR: minimise ``sum x'Qx + u'Ru + 2 x'N u``; returns ``(K, X)`` with ``u = -K x``.

    Raises:
        DesignError: bad weights or no stabilising Riccati solution.
    """
    Ad = np.asarray(Ad, dtype=float)
    Bd = np.asarray(Bd, dtype=float).reshape(Ad.shape[0], -1)
    Qm, Rm = check_weights(Q, R, Ad.shape[0], Bd.shape[1])
    Nm = np.zeros(Bd.shape) if N is None else np.asarray(N, dtype=float).reshape(Bd.shape)
    try:
        X = sla.solve_discrete_are(Ad, Bd, Qm, Rm, s=Nm)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"the discrete Riccati equation has no stabilising solution ({exc}); is (A, Q) detectable?"
        ) from None
    K = np.linalg.solve(Rm + Bd.T @ X @ Bd, Bd.T @ X @ Ad + Nm.T)
    return K, X


@dataclass(frozen=True)
class SampledCost:
    """A continuous plant and quadratic cost sampled exactly over one period (Van Loan, 1978).

    ``x_{k+1} = Ad x_k + Bd u_k`` and ``int_{k ts}^{(k+1) ts} x'Qx + u'Ru dt =
    x_k' Qd x_k + 2 x_k' Nd u_k + u_k' Rd u_k`` for a held ``u_k``.
    """

    Ad: np.ndarray  # [-] state transition over one period
    Bd: np.ndarray  # [state unit / (N m)] input matrix of the zero-order hold
    Qd: np.ndarray  # [cost / state^2] sampled state weight
    Rd: np.ndarray  # [cost / (N m)^2] sampled input weight
    Nd: np.ndarray  # [cost / (state N m)] sampled cross weight
    ts: float  # [s] sample period

    def __post_init__(self) -> None:
        _check_ts(self.ts)


def discretise_cost(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray | float, ts: float
) -> SampledCost:
    """Sample the plant and the cost ``int x'Qx + u'Ru dt`` exactly, as MATLAB's ``lqrd`` does.

    With ``M = [[A, B], [0, 0]]`` and ``W = blkdiag(Q, R)``, Van Loan's block
    exponential ``expm([[-M', W], [0, M]] ts) = [[F11, F12], [0, F22]]`` gives
    ``F22 = expm(M ts)`` (hence ``Ad, Bd``) and ``F22' F12 = int_0^ts
    expm(M' t) W expm(M t) dt = [[Qd, Nd], [Nd', Rd]]``.
    """
    ts = _check_ts(ts)
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    Qm, Rm = check_weights(Q, R, n, m)
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    W = sla.block_diag(Qm, Rm)
    big = np.zeros((2 * (n + m), 2 * (n + m)))
    big[: n + m, : n + m] = -M.T
    big[: n + m, n + m :] = W
    big[n + m :, n + m :] = M
    E = sla.expm(big * ts)
    F22 = E[n + m :, n + m :]
    S = F22.T @ E[: n + m, n + m :]
    S = 0.5 * (S + S.T)
    return SampledCost(Ad=F22[:n, :n], Bd=F22[:n, n:], Qd=S[:n, :n], Rd=S[n:, n:], Nd=S[:n, n:], ts=ts)


def lqrd(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray | float, ts: float
) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR for a continuous plant and cost, like MATLAB's ``lqrd(A, B, Q, R, Ts)``; ``(K, X)``.

    The continuous cost is sampled exactly (:func:`discretise_cost`) and the
    discrete Riccati equation with the cross term ``Nd`` is solved on the
    zero-order-hold model. Kasahara section 3.2 computes its gain this way.
    Plain :func:`dlqr_gain` on ``(Ad, Bd, Q, R)`` is a different design.

    Raises:
        DesignError: bad weights, non-positive ``ts``, or not controllable.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    check_controllable(A, B)
    cost = discretise_cost(A, B, Q, R, ts)
    return dlqr_gain(cost.Ad, cost.Bd, cost.Qd, cost.Rd, cost.Nd)


# --------------------------------------------------------- sampling and margins
def unstable_pole(A: np.ndarray) -> float:
    """The largest real part among the eigenvalues of ``A`` (``sqrt(b)`` for the upright, (15.27)) [1/s]."""
    return float(np.max(np.linalg.eigvals(np.asarray(A, dtype=float)).real))


@dataclass(frozen=True)
class SamplingLimit:
    """One row of Table 15.4: the phase margin a sample period allows, (15.27)-(15.31)."""

    ts: float  # [s] sample period
    omega_s: float  # [rad/s] sampling frequency 2 pi / ts
    omega_a: float  # [rad/s] available bandwidth omega_s / ratio, (15.29)
    s_min: float  # [-] minimal sensitivity exp(pi p / omega_a), (15.28)
    r: float  # [-] distance of the loop's polar plot to -1, 1 / s_min
    phase_margin_deg: float  # [deg] K_f of (15.31)

    def __post_init__(self) -> None:
        _check_ts(self.ts)


def sampling_limit(pole: float, ts: float, ratio: float = 16.0) -> SamplingLimit:
    """The Table 15.4 row for an unstable real pole ``pole = sqrt(b)`` [1/s] and a sample period ``ts``.

    ``omega_s = 2 pi / ts``; ``Omega_a = omega_s / ratio`` (15.29); ``S_min = exp(pi pole /
    Omega_a)`` (15.28); ``r = 1 / S_min``; the intersection of ``|L| = 1`` with the
    circle of radius ``r`` about ``-1`` is ``x = (r^2 - 2) / 2``, ``y = -sqrt(1 - x^2)``
    (15.30); and ``K_f = arctan(y / x)`` (15.31), taken on the principal branch.
    Since ``x < 0`` and ``y < 0``, that is the angle between the point and the
    negative real axis, i.e. the phase margin ``180 deg + atan2(y, x) = 2 arcsin(r / 2)``;
    the printed Table 15.4 values follow that convention.

    Raises:
        DesignError: a non-positive ``ts``, ``ratio`` or ``pole``.
    """
    ts = _check_ts(ts)
    if not (math.isfinite(pole) and pole > 0.0):
        raise DesignError(f"the unstable pole must be a finite number > 0 [1/s], got {pole!r}")
    if not (math.isfinite(ratio) and ratio > 0.0):
        raise DesignError(f"ratio omega_s / Omega_a must be > 0, got {ratio!r}")
    omega_s = 2.0 * math.pi / ts
    omega_a = omega_s / ratio
    s_min = math.exp(math.pi * pole / omega_a)
    r = 1.0 / s_min
    x = (r * r - 2.0) / 2.0
    y = -math.sqrt(1.0 - x * x)
    return SamplingLimit(
        ts=ts,
        omega_s=omega_s,
        omega_a=omega_a,
        s_min=s_min,
        r=r,
        phase_margin_deg=math.degrees(math.atan(y / x)),
    )


@dataclass(frozen=True)
class Margins:
    """Stability margins of a loop ``L`` broken at the plant input (``1 + L = 0`` closes it).

    Computed from the frequency response on a dense grid with each crossing
    refined by root finding (python-control 0.10's ``stability_margins`` reports
    spurious crossovers for discrete loops with poles at ``z = 1``). An open-loop
    unstable plant is only stable between a lower and an upper gain factor, so
    both are reported.
    """

    gain_margin: float  # [-] smallest factor > 1 on the loop gain that reaches -1; inf if none
    gain_margin_lower: float  # [-] largest factor < 1 that reaches -1; 0 if none
    phase_margin_deg: float  # [deg] smallest 180 + arg L over the gain crossovers; inf if none
    gain_crossover: float  # [rad/s] the crossover of that phase margin (|L| = 1); nan if none
    stability_margin: float  # [-] smallest |1 + L| over the grid (= 1 / max |S|)
    ts: float | None = None  # [s] sample period of a discrete loop, None if continuous

    @property
    def delay_margin(self) -> float:
        """The extra delay the loop tolerates, ``PM / omega_c`` [s]."""
        if not (self.gain_crossover > 0.0 and math.isfinite(self.phase_margin_deg)):
            return math.inf
        return math.radians(self.phase_margin_deg) / self.gain_crossover


def _loop_response(
    Af: np.ndarray, Bf: np.ndarray, K: np.ndarray, w: np.ndarray, ts: float | None
) -> np.ndarray:
    pts = 1j * w if ts is None else np.exp(1j * w * ts)
    n = Af.shape[0]
    M = pts[:, None, None] * np.eye(n)[None] - Af[None]
    x = np.linalg.solve(M, np.broadcast_to(Bf[:, :1], (len(w), n, 1)))
    out: np.ndarray = (K[0] @ x[..., 0].T).reshape(-1)
    return out


def _margins(Af: np.ndarray, Bf: np.ndarray, K: np.ndarray, ts: float | None) -> Margins:
    from scipy.optimize import brentq

    if ts is None:
        lam = np.abs(np.concatenate((np.linalg.eigvals(Af), np.linalg.eigvals(Af - Bf @ K))))
        scale = max(float(lam.max()), 1.0)
        w = np.logspace(math.log10(scale) - 6.0, math.log10(scale) + 4.0, 20001)
    else:
        nyq = math.pi / ts
        w = np.logspace(math.log10(nyq) - 7.0, math.log10(nyq * (1.0 - 1e-9)), 20001)

    def resp(om: float) -> complex:
        return complex(_loop_response(Af, Bf, K, np.array([om]), ts)[0])

    L = _loop_response(Af, Bf, K, w, ts)
    logmag = np.log(np.abs(L))
    pms: list[tuple[float, float]] = []
    for i in np.nonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:]))[0]:
        om = brentq(lambda v: math.log(abs(resp(v))), w[i], w[i + 1], xtol=1e-12 * w[i])
        pm = 180.0 + math.degrees(np.angle(resp(om)))
        pms.append((pm if pm <= 180.0 else pm - 360.0, om))
    upper, lower = math.inf, 0.0
    im = L.imag
    for i in np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0) & (L.real[1:] < 0))[0]:
        om = brentq(lambda v: resp(v).imag, w[i], w[i + 1], xtol=1e-12 * w[i])
        factor = 1.0 / abs(resp(om))
        if factor > 1.0:
            upper = min(upper, factor)
        else:
            lower = max(lower, factor)
    pm, wc = min(pms) if pms else (math.inf, math.nan)
    return Margins(
        gain_margin=upper,
        gain_margin_lower=lower,
        phase_margin_deg=pm,
        gain_crossover=wc,
        stability_margin=float(np.abs(1.0 + L).min()),
        ts=ts,
    )


def loop_margins(A: np.ndarray, B: np.ndarray, K: np.ndarray, ts: float | None = None) -> Margins:
    """Margins of the loop broken at the plant input, ``L = K (sI - A)^-1 B`` (``u = -K x``).

    With ``ts`` the plant is sampled with a zero-order hold and the loop is
    ``L(z) = K (zI - Ad)^-1 Bd``, the margins of the discrete implementation.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    K = np.asarray(K, dtype=float).reshape(B.shape[1], A.shape[0])
    if ts is None:
        return _margins(A, B, K, None)
    Ad, Bd = zoh(A, B, ts)
    return discrete_loop_margins(Ad, Bd, K, ts)


def discrete_loop_margins(Ad: np.ndarray, Bd: np.ndarray, K: np.ndarray, ts: float) -> Margins:
    """Margins of the discrete loop ``L(z) = K (zI - Ad)^-1 Bd`` with sample period ``ts`` [s]."""
    ts = _check_ts(ts)
    Ad = np.asarray(Ad, dtype=float)
    Bd = np.asarray(Bd, dtype=float).reshape(Ad.shape[0], -1)
    K = np.asarray(K, dtype=float).reshape(Bd.shape[1], Ad.shape[0])
    return _margins(Ad, Bd, K, ts)


def delayed_phase_margin(phase_margin_deg: float, crossover: float, delay: float) -> float:
    """Phase margin with a pure delay: ``PM - omega_c T 180 / pi`` [deg] (section 15.6)."""
    return phase_margin_deg - math.degrees(crossover * delay)
