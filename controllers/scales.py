"""The rig's own units, from the Pinocchio model: energy, time, torque and a sample period.

Every gain that depends on the rig is expressed in these units, so that one law works on a
5 g pendulum and on a 10 kg one. Nothing here reads a preset's fields: the lumped numbers
come from the model's mass matrix and potential energy at known angles (the structure of
(15.9), Acosta (2.9) and Kasahara (14), which Pinocchio evaluates for any two-joint chain):

* ``mgl = m1 g l1``, half the potential-energy drop from upright to hanging [N m];
* ``m22 = J1 + m1 l1^2``, the pendulum's inertia about its pivot, ``M22`` [kg m^2];
* ``m12 = m1 l1 L0``, the coupling ``M12`` at the upright [kg m^2];
* ``w0 = sqrt(mgl / m22)``, the pendulum's natural angular frequency [rad/s];
* the arm's effective inertia ``M11 - M12^2 / M22`` (hanging and upright) [kg m^2];
* the *natural torque* ``(M11 - M12^2/M22) mgl / M12`` (hanging), the torque that gives the
  pendulum pivot an acceleration ``g`` and, at the upright, holds the pendulum 1 rad from
  the vertical [N m];
* the torque limit (``math.inf`` for none) and the run's sample period.

:func:`derived_ts` picks a sample period from the dynamics when the rig declares none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from furuta_pin.errors import ControllerError
from furuta_pin.model.declared import declared
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import linearise, unstable_pole

__all__ = ["TS_GRID", "RigScales", "derived_ts"]

#: The sample periods :func:`derived_ts` chooses from [s] (a 1-2-5 series). The grid reaches below the
#: simulator's default 1 ms RK4 substep (the substep then equals the period): on a rig whose arm's
#: effective inertia is tens of times below ``M12^2 / M22`` the upright pole is 120-170 1/s, and at
#: 1 ms (``p_u ts`` = 0.12-0.17) the linearising torque held over a sample misses the commanded arm
#: acceleration so far that the swing-up stalls (URDF family seeds 39, 40, 52, 57 of
#: ``bench/urdf_family_catch.py``).
TS_GRID: tuple[float, ...] = (0.0001, 0.0002, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.02)

#: ``p_u ts`` of a derived sample period at most (``p_u`` the upright's unstable pole).
TS_POLE_PRODUCT = 0.05


def derived_ts(model: FurutaModel) -> float:
    """The largest period of :data:`TS_GRID` with ``p_u ts <= 0.05`` (else the smallest) [s].

    ``p_u`` is the unstable pole of the upright linearisation [1/s]; the presets' own periods
    give ``p_u ts`` = 0.012 (acosta) to 0.097 (textbook rig), so 0.05 sits inside the range
    their builders chose.
    """
    A, _ = linearise(model)
    pole = unstable_pole(A)
    fitting = [ts for ts in TS_GRID if pole * ts <= TS_POLE_PRODUCT]
    return max(fitting) if fitting else min(TS_GRID)


@dataclass(frozen=True)
class RigScales:
    """The units of a rig (see the module docstring).

    Attributes:
        mgl: ``m1 g l1`` [N m].
        m22: ``M22`` [kg m^2].
        m12: ``M12`` at the upright [kg m^2].
        m11_up: ``M11`` at the upright [kg m^2].
        m11_down: ``M11`` hanging [kg m^2].
        g: gravity's magnitude [m/s^2].
        torque_limit: the actuator's limit [N m] (``math.inf`` for none).
        ts: the run's sample period [s].
    """

    mgl: float  # [N m]
    m22: float  # [kg m^2]
    m12: float  # [kg m^2]
    m11_up: float  # [kg m^2]
    m11_down: float  # [kg m^2]
    g: float  # [m/s^2]
    torque_limit: float  # [N m]
    ts: float  # [s]

    def __post_init__(self) -> None:
        for name in ("mgl", "m22", "m12", "m11_up", "m11_down", "g", "ts"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ControllerError(f"RigScales field '{name}' must be a finite number > 0, got {value!r}")
        if not self.torque_limit > 0:
            raise ControllerError(f"RigScales field 'torque_limit' must be > 0, got {self.torque_limit!r}")

    @classmethod
    def of(cls, model: FurutaModel, ts: float | None = None, torque_limit: float | None = None) -> RigScales:
        """The scales of ``model`` at the sample period ``ts`` and under ``torque_limit``.

        Args:
            model: any Furuta model (a preset or a URDF).
            ts: the run's sample period [s]; ``None``: the declared one, else :func:`derived_ts`.
            torque_limit: [N m]; ``None``: the declared one (``math.inf`` if none).

        Raises:
            ControllerError: the model's pendulum has no weight moment or no coupling at the upright.
        """
        facts = declared(model)
        if ts is None:
            ts = facts.ts if facts.ts is not None else derived_ts(model)
        if torque_limit is None:
            torque_limit = facts.torque_limit
        up = model.mass_matrix(np.zeros(2))
        down = model.mass_matrix(np.array([0.0, math.pi]))
        mgl = -model.potential_energy(np.array([0.0, math.pi])) / 2.0
        g = float(np.linalg.norm(np.asarray(model.pin_model.gravity.linear)))
        if not mgl > 0 or not up[0, 1] > 0:
            raise ControllerError(
                f"{model!r}: the pendulum needs a weight moment m1 g l1 > 0 and a coupling M12 > 0 at the "
                f"upright (got {mgl:.4g} N m and {up[0, 1]:.4g} kg m^2)"
            )
        return cls(
            mgl=float(mgl),
            m22=float(up[1, 1]),
            m12=float(up[0, 1]),
            m11_up=float(up[0, 0]),
            m11_down=float(down[0, 0]),
            g=g,
            torque_limit=float(torque_limit),
            ts=float(ts),
        )

    @property
    def w0(self) -> float:
        """The pendulum's natural angular frequency ``sqrt(m1 g l1 / M22)`` [rad/s]."""
        return math.sqrt(self.mgl / self.m22)

    @property
    def period(self) -> float:
        """The pendulum's natural period ``2 pi / w0`` [s]."""
        return 2.0 * math.pi / self.w0

    @property
    def arm_length(self) -> float:
        """The pivot's distance from the arm axis, ``L0 = M12 g / (m1 g l1)`` [m]."""
        return self.m12 * self.g / self.mgl

    @property
    def arm_inertia_down(self) -> float:
        """The arm's effective inertia hanging, ``M11 - M12^2 / M22`` [kg m^2]."""
        return self.m11_down - self.m12**2 / self.m22

    @property
    def arm_inertia_up(self) -> float:
        """The arm's effective inertia at the upright, ``M11 - M12^2 / M22`` [kg m^2]."""
        return self.m11_up - self.m12**2 / self.m22

    @property
    def natural_torque(self) -> float:
        """``(M11 - M12^2/M22) m1 g l1 / M12`` hanging: the pivot accelerates at ``g`` [N m]."""
        return self.arm_inertia_down * self.mgl / self.m12

    @property
    def limited(self) -> bool:
        """The actuator has a finite torque limit."""
        return math.isfinite(self.torque_limit)

    @property
    def torque(self) -> float:
        """The torque unit of the gains: the limit, but at most the natural torque [N m]."""
        return min(self.torque_limit, self.natural_torque)
