"""Åström-Furuta energy swing-up [Acosta ref. 1], on the arm acceleration.

Åström and Furuta (2000) neglect the pendulum's reaction on the arm and treat
the arm acceleration ``a`` as the input. The pendulum's own energy (zero upright,
``theta_pend = 0``)

    E_p = (J1 + m1 l1^2) dtheta_pend^2 / 2 + m1 g l1 (cos theta_pend - 1)

then obeys ``dE_p/dt = -m1 l1 L0 cos(theta_pend) dtheta_pend a`` (the package's
``M_12 = m1 l1 L0 cos theta_pend``; on the full Furuta model the centripetal term
``m1 l1^2 sin cos dtheta_arm^2`` adds work that does not depend on ``a``, which the
reduced model neglects), and the classical law

    a = sat_{a_max}( k ((E_p - E_0) / (m1 g l1)) sign(dtheta_pend cos theta_pend) )

gives ``dE_p/dt = -m1 l1 L0 k ((E_p - E_0) / m1 g l1) |dtheta_pend cos theta_pend|``: the
energy converges monotonically to the target ``E_0`` (Åström-Furuta's ``E_0 = 0`` is
the homoclinic orbit through the upright). The torque is computed from ``a`` by
collocated partial feedback linearisation on the full model (:mod:`.pfl`), which
restores the reaction the design neglected.

Two additions make it a practical swing-up for a catch by a stabiliser (both off
by default, so the default is the law above):

* ``e_margin``: the target ``E_0 = e_margin * m1 g l1`` slightly above zero, so the
  pendulum reliably passes over the top instead of creeping towards it (with
  ``E_0 = 0`` it only reaches the upright in infinite time, and an energy
  estimate biased by a few mJ, as a 10 ms backward difference gives, turns it
  back short of any catch region);
* ``kp_arm``, ``kd_arm``: an arm PD term ``- kp_arm theta_arm - kd_arm dtheta_arm``
  added to ``a`` (the arm is otherwise not regulated and drifts by turns).

``coupled=True`` (the rig-scaled law of :meth:`AstromFurutaSwingUp.scaled`, the default run's)
regulates the pendulum's energy in the frame of the turning arm instead, the Jacobi integral

    E_J = M22 dtheta_pend^2 / 2 + V(theta_pend) - V(0) - (M11(theta_pend) - M11(0)) dtheta_arm^2 / 2,

which equals ``E_p`` at the upright. With the arm acceleration ``a`` imposed by the partial
feedback linearisation, the pendulum row of the full model ``M22 ddtheta_pend = -M12 a +
M11' dtheta_arm^2 / 2 - V'`` gives ``dE_J/dt = -a (M12 dtheta_pend + (M11 - M11(0)) dtheta_arm)``
exactly (``M`` depends on ``theta_pend`` alone on a level base): no centripetal drift, which
under the classical law throws ``E_p`` off by tenths of ``m1 g l1`` on a rig whose pendulum
outweighs its arm (it swings the arm fast). The coupled law is

    a = sat_{a_max}( k ((E_J - E_0) / (m1 g l1)) sign(M12 dtheta_pend) ) - kd_arm dtheta_arm,

saturated again to ``a_max``: the switching uses the pendulum's part of the coupling only
(switching on the whole of it, ``a`` drives its own arm-rate term to zero and the pumping stalls
in a sliding mode), and the energy term saturates on its own, so that the arm damping cannot
overrule it.

From rest exactly at the bottom ``sign(dtheta cos theta) = 0``; the law then kicks
with ``sign = +1`` (a real rig starts from its sensor noise; a simulation does not).
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import N_MEM, Kernel, initial_memory, njit
from furuta_pin.controllers.lumped import N_MODEL, model_block, model_terms
from furuta_pin.controllers.pfl import affine_terms, arm_torque
from furuta_pin.controllers.scales import RigScales
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.validate import require_number

__all__ = ["ASTROM_UNITS", "AstromFurutaSwingUp", "astrom_law", "astrom_torque"]

#: The largest magnitude of the energy integral [m1 g l1].
INTEGRAL_CLAMP = 0.15

#: The energy integral runs only while the error is smaller than this [m1 g l1] (no wind-up
#: while the law pumps from hanging).
INTEGRAL_BAND = 0.2

#: The share of the torque limit the clipped acceleration may ask of the linearising torque [-].
TORQUE_SHARE = 0.95

#: The gains of :meth:`AstromFurutaSwingUp.scaled` in the rig's units: the pivot acceleration
#: limit ``L0 a_max`` as a fraction of ``g``, the energy gain ``k`` in units of ``a_max``, the
#: arm damping in units of ``w0`` and the energy integral in units of ``w0``. The last three are the
#: textbook rig's hand-tuned ``astrom`` entry (k = 60, a_max = 30 rad/s^2, arm rate 3 1/s) divided
#: by its scales (g / L0 = 63.3 rad/s^2, w0 = 7.12 rad/s), rounded. The pivot limit is measured:
#: with the catch region grown by its sampled region of attraction, 0.7 g catches all 48 feasible
#: rigs of ``bench/urdf_family_catch.py --seeds 60`` (0.5 g: 47, seed 34 missed; 0.6 g: 45) and
#: the textbook rig at 1.10 s (0.5 g: 1.87 s). The entry's arm position gain (3 1/s^2) is not
#: carried over: the default run holds the arm where it is caught, and a position term on an arm
#: that has turned several times overrules the energy law.
ASTROM_UNITS: dict[str, float] = {
    "pivot_g": 0.7,
    "k_per_a_max": 6.0,
    "kd_w0": 0.42,
    "ki_w0": 0.08,
}

#: The law's settings in the parameter vector: ``(k, a_max, E_0, kp_arm, kd_arm, ki, coupled, torque_limit,
#: M11(0), M22(0), m1 g l1)``.
N_ASTROM = 11

#: The law's memory after the shared slots (:mod:`.kernel`): the energy integral and the time of the
#: last sample (``-inf`` before the first).
MEM_INTEGRAL, MEM_T_LAST = N_MEM, N_MEM + 1


@njit
def astrom_acceleration(
    g: np.ndarray,
    mem: np.ndarray,
    t: float,
    a: float,
    p: float,
    va: float,
    vp: float,
    m11: float,
    m12: float,
    m22: float,
    drop: float,
) -> float:
    """The commanded arm acceleration [rad/s^2] of the swing-up (module docstring), before the torque clip.

    Args:
        g: the settings (:data:`N_ASTROM`, see there).
        mem: the memory; ``mem[MEM_INTEGRAL]`` and ``mem[MEM_T_LAST]`` are advanced to ``t`` [s]
            (``t`` nan: the integral is not advanced).
        t: the time [s].
        a: arm angle [rad].
        p: pendulum angle [rad].
        va: arm rate [rad/s].
        vp: pendulum rate [rad/s].
        m11: ``M11`` at the state [kg m^2].
        m12: ``M12`` [kg m^2].
        m22: ``M22`` [kg m^2].
        drop: ``V(a, p) - V(a, 0)`` [J] (the coupled law's potential).
    """
    k, a_max, e0, kp, kd, ki, coupled = g[0], g[1], g[2], g[3], g[4], g[5], g[6]
    m11_up, m22_0, mgl = g[8], g[9], g[10]
    if coupled != 0.0:
        d11 = m11 - m11_up
        energy = 0.5 * m22 * vp**2 + drop - 0.5 * d11 * va**2
        s = m12 * vp
    else:
        energy = 0.5 * m22_0 * vp**2 + mgl * (math.cos(p) - 1.0)
        s = vp * math.cos(p)
    err = (energy - e0 * mgl) / mgl
    if not math.isnan(t):
        last = mem[MEM_T_LAST]
        if ki > 0.0 and last != -math.inf and t > last and abs(err) < INTEGRAL_BAND:
            mem[MEM_INTEGRAL] += ki * err * (t - last)
            mem[MEM_INTEGRAL] = max(-INTEGRAL_CLAMP, min(INTEGRAL_CLAMP, mem[MEM_INTEGRAL]))
        mem[MEM_T_LAST] = t
        err += mem[MEM_INTEGRAL]
    sign = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
    if sign == 0.0 and err < 0.0 and vp == 0.0:
        sign = 1.0  # at rest below the target, kick in a fixed direction to start
    arm = -kp * a - kd * va
    if coupled != 0.0:  # the energy term saturates on its own: the arm PD cannot overrule it
        acc = max(-a_max, min(a_max, k * err * sign)) + arm
    else:
        acc = k * err * sign + arm
    return float(max(-a_max, min(a_max, acc)))


@njit
def astrom_torque(
    limit: float, acc: float, m11: float, m12: float, m22: float, h1: float, h2: float
) -> float:
    """The collocated linearising torque [N m] (:mod:`.pfl`) of the arm acceleration ``acc`` [rad/s^2].

    ``acc`` is first clipped, state by state, to the range whose torque stays within
    :data:`TORQUE_SHARE` of ``limit`` [N m] (``inf``: no clip).
    """
    alpha, beta = affine_terms(m12, m22, h2)
    if math.isinf(limit):
        return arm_torque(m11, m12, h1, alpha, beta, acc)
    tau0 = arm_torque(m11, m12, h1, alpha, beta, 0.0)
    inertia = m11 + m12 * beta  # M11 - M12^2/M22 > 0, the slope of arm_torque (no cancellation at any speed)
    room = TORQUE_SHARE * limit
    acc = max((-room - tau0) / inertia, min((room - tau0) / inertia, acc))
    return tau0 + inertia * acc


@njit
def astrom_law(prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float) -> float:
    """The swing-up as a kernel: the model block (:mod:`.lumped`), then the settings (:data:`N_ASTROM`)."""
    m11, m12, m22, h1, h2, energy = model_terms(prm, a, p, va, vp)[:6]
    kin = 0.5 * (m11 * va * va + 2.0 * m12 * va * vp + m22 * vp * vp)
    drop = energy - kin - model_terms(prm, a, 0.0, 0.0, 0.0)[5]
    g = prm[N_MODEL:]
    acc = astrom_acceleration(g, mem, t, a, p, va, vp, m11, m12, m22, drop)
    return astrom_torque(g[7], acc, m11, m12, m22, h1, h2)


def _fresh_memory() -> np.ndarray:
    """The law's memory after a reset: the shared slots, no integral, no sample yet."""
    return np.append(initial_memory(), (0.0, -math.inf))


class AstromFurutaSwingUp(Controller):
    """Åström-Furuta energy swing-up.

    Args:
        model: the plant model (pendulum parameters and the torque map).
        k: energy gain [rad/s^2] per unit of normalised energy ``E_p / (m1 g l1)``.
        a_max: arm-acceleration limit [rad/s^2] (Åström-Furuta's ``n g``, here on the arm).
        e_margin: the energy target ``E_0`` in units of ``m1 g l1`` (0: the homoclinic orbit).
        kp_arm: arm-position gain of the added PD term [1/s^2].
        kd_arm: arm-rate gain of the added PD term [1/s].
        ki: integral gain on the normalised energy error [1/s] (0: none); the integral, clamped
            to ``+-INTEGRAL_CLAMP`` in units of ``m1 g l1`` and run only within ``INTEGRAL_BAND`` of
            the target, removes the steady energy shortfall
            that bearing damping leaves under a proportional law.
        coupled: regulate the Jacobi energy ``E_J`` in the arm's frame (see the module docstring)
            instead of ``E_p``.
        torque_limit: the actuator's limit [N m] (``math.inf``: none); the commanded acceleration is
            clipped, state by state, to the range whose linearising torque stays within
            :data:`TORQUE_SHARE` of it (the arm's effective inertia ``M11 - M12^2/M22`` grows
            several-fold from hanging to horizontal on a rig whose pendulum outweighs its arm, where
            a fixed ``a_max`` would saturate the torque and break the linearisation).
    """

    name = "swingup_astrom"

    def __init__(
        self,
        model: FurutaModel,
        k: float = 60.0,
        a_max: float = 30.0,
        e_margin: float = 0.0,
        kp_arm: float = 0.0,
        kd_arm: float = 0.0,
        ki: float = 0.0,
        coupled: bool = False,
        torque_limit: float = math.inf,
    ) -> None:
        for nm, value in (("k", k), ("a_max", a_max)):
            require_number(f"AstromFurutaSwingUp '{nm}'", value, error=ControllerError)
        for nm, value in (("e_margin", e_margin), ("kp_arm", kp_arm), ("kd_arm", kd_arm), ("ki", ki)):
            require_number(f"AstromFurutaSwingUp '{nm}'", value, bound="non_negative", error=ControllerError)
        self.model = model
        self.k = k
        self.a_max = a_max
        self.e_margin = e_margin
        self.kp_arm = kp_arm
        self.kd_arm = kd_arm
        self.ki = ki
        self.coupled = bool(coupled)
        if not torque_limit > 0:
            raise ControllerError(f"AstromFurutaSwingUp 'torque_limit' must be > 0 N m, got {torque_limit!r}")
        self.torque_limit = float(torque_limit)
        self.reset()
        M = model.mass_matrix(np.zeros(2))
        self._m22 = float(M[1, 1])
        self._m11_up = float(M[0, 0])
        self._mgl = float(-model.potential_energy(np.array([0.0, math.pi])) / 2.0)

    @classmethod
    def scaled(cls, model: FurutaModel, scales: RigScales, e_margin: float = 0.1) -> AstromFurutaSwingUp:  # noqa: D417
        """The law in the rig's units (:data:`ASTROM_UNITS`), feasible under its torque limit.

        ``a_max = min(0.7 g / L0, 0.8 tau_max / (M11 - M12^2/M22))``: 0.7 ``g`` at the pivot,
        but never more than 80 % of what the torque limit gives the arm's effective inertia
        (hanging), and clipped state by state to what the limit delivers; ``k = 6 a_max``; arm
        damping ``0.42 w0`` and no arm position term; the energy integral ``0.08 w0``; the coupled
        (Jacobi) energy.

        Args:
            model: the plant model.
            scales: the rig's units and torque limit.
            e_margin: the energy target ``E_0`` in units of ``m1 g l1``.
        """
        u = ASTROM_UNITS
        a_max = u["pivot_g"] * scales.g / scales.arm_length
        if scales.limited:
            a_max = min(a_max, 0.8 * scales.torque_limit / scales.arm_inertia_down)
        w0 = scales.w0
        return cls(
            model,
            k=u["k_per_a_max"] * a_max,
            a_max=a_max,
            e_margin=e_margin,
            kp_arm=0.0,
            kd_arm=u["kd_w0"] * w0,
            ki=u["ki_w0"] * w0,
            coupled=True,
            torque_limit=scales.torque_limit,
        )

    @property
    def target_energy(self) -> float:
        """``E_0`` [J]."""
        return self.e_margin * self._mgl

    def pendulum_energy(self, x: np.ndarray) -> float:
        """``E_p`` [J] (``E_J`` when ``coupled``), zero upright at rest, ``-2 m1 g l1`` hanging at rest."""
        if not self.coupled:
            return 0.5 * self._m22 * float(x[3]) ** 2 + self._mgl * (math.cos(float(x[1])) - 1.0)
        return self._jacobi(x)[0]

    def _jacobi(self, x: np.ndarray) -> tuple[float, float]:
        """``(E_J, M12 dtheta_pend + (M11 - M11(0)) dtheta_arm)`` at ``x`` (the coupled law's terms)."""
        q = np.array((float(x[0]), float(x[1])))
        M = self.model.mass_matrix(q)
        d11 = float(M[0, 0]) - self._m11_up
        drop = self.model.potential_energy(q) - self.model.potential_energy(np.array((q[0], 0.0)))
        energy = 0.5 * float(M[1, 1]) * float(x[3]) ** 2 + drop - 0.5 * d11 * float(x[2]) ** 2
        return energy, float(M[0, 1]) * float(x[3])

    def reset(self) -> None:
        """Clear the energy integral."""
        self._mem = _fresh_memory()

    @property
    def integral(self) -> float:
        """The energy integral ``ki int err dt`` [m1 g l1] (normalised, clamped)."""
        return float(self._mem[MEM_INTEGRAL])

    def _settings(self) -> np.ndarray:
        """The law's settings vector (:data:`N_ASTROM`)."""
        return np.array(
            (
                self.k,
                self.a_max,
                self.e_margin,
                self.kp_arm,
                self.kd_arm,
                self.ki,
                1.0 if self.coupled else 0.0,
                self.torque_limit,
                self._m11_up,
                self._m22,
                self._mgl,
            )
        )

    def _terms(self, x: np.ndarray) -> tuple[float, float, float, float, float, float]:
        """``(M11, M12, M22, h1, h2, V(a, p) - V(a, 0))`` from Pinocchio at ``x``."""
        q, v = x[:2], x[2:]
        M = self.model.mass_matrix(q)
        h = self.model.nonlinear_effects(q, v)
        drop = self.model.potential_energy(q) - self.model.potential_energy(np.array((q[0], 0.0)))
        return float(M[0, 0]), float(M[0, 1]), float(M[1, 1]), float(h[0]), float(h[1]), float(drop)

    def arm_acceleration(self, x: np.ndarray, t: float | None = None) -> float:
        """The commanded arm acceleration [rad/s^2] (``t`` [s] advances the energy integral)."""
        x = np.asarray(x, dtype=float)
        tt = math.nan if t is None else float(t)
        m11, m12, m22, _, _, drop = self._terms(x)
        xs = (float(x[0]), float(x[1]), float(x[2]), float(x[3]))
        return float(astrom_acceleration(self._settings(), self._mem, tt, *xs, m11, m12, m22, drop))

    def kernel(self) -> Kernel | None:
        """The law as a compiled kernel (:func:`astrom_law`), its integral in the memory; ``None``: no closed form."""
        block = model_block(self.model)
        if block is None:
            return None
        return Kernel(
            astrom_law,
            np.append(block, self._settings()),
            (self.name, self.name),
            restore=self._restore,
            name=self.name,
            memory=self._mem.copy(),
            fresh=_fresh_memory(),
        )

    def _restore(self, mem: np.ndarray) -> None:
        """Take the integral and the last sample time from a kernel memory vector."""
        self._mem[MEM_INTEGRAL : MEM_T_LAST + 1] = mem[MEM_INTEGRAL : MEM_T_LAST + 1]

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: :func:`astrom_acceleration`, then :func:`astrom_torque`, on Pinocchio's ``M``, ``h``, ``V``."""
        x = np.asarray(x, dtype=float)
        m11, m12, m22, h1, h2, drop = self._terms(x)
        xs = (float(x[0]), float(x[1]), float(x[2]), float(x[3]))
        acc = astrom_acceleration(self._settings(), self._mem, float(t), *xs, m11, m12, m22, drop)
        return float(astrom_torque(self.torque_limit, acc, m11, m12, m22, h1, h2))
