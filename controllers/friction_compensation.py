"""Friction compensation (Acosta section 2.4, Fig. 4): any controller plus a LuGre observer.

The wrapper runs the LuGre model (2.28)-(2.30) as an observer on the *measured* arm
velocity and adds its friction estimate to the inner controller's torque (positive
feedback of ``tau_r``, so that the compensated arm behaves as the conservative model):

    tau = inner(t, x) + tau_r_hat,     tau_r_hat = sigma0 z + sigma1 dz/dt + sigma2 v_meas.

The observer state is advanced once per control sample with the exact update
(:meth:`furuta_pin.plant.friction.LuGreParams.z_step`) over ``ts``, holding the measured
velocity, so it is stable for any ``sigma0``.

With encoders, the measured rate is a difference of quantised angles (6.1 rad/s steps on
the ``acosta`` rig) and ``sigma1 dz/dt`` turns it into torque noise of 10 N m and more.
Given an ``observer`` (:class:`~furuta_pin.controllers.velocity_observer.StateObserver`
with the LuGre law), the wrapper closes the loop of Fig. 4 in software: an extended
Kalman filter of the rigid bodies (2.9) plus the bristle state (2.28), driven by the
applied torque and corrected by the encoder angles, estimates the rates and ``z``; the
added torque is (2.30) at the estimate, and the inner controller receives the
estimated state instead of the measured one.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from furuta_pin.controllers.base import Controller, Wrapper, innermost
from furuta_pin.controllers.kernel import Kernel, compile_composed, kernel_of, njit, wrap_kernel
from furuta_pin.controllers.velocity_observer import (
    LiveKernel,
    ObserverConfig,
    StateObserver,
    observed_compensation_law,
    observer_kernel,
)
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.plant.friction import LuGreParams, friction_params, friction_z_step

__all__ = ["MAX_HELD_KICK", "FrictionCompensated", "compensated_law", "held_kick", "lugre_estimate"]

#: The largest arm-rate change [w0] that a Coulomb-level torque error held over one sample may
#: cause, ``tau_c ts / (M11 - M12^2/M22)``, for the compensated balance to hold. Measured on acosta
#: (``sim --rig acosta --ts T``, encoders, the observer): balanced with ``|theta_pend|`` at most
#: 0.007, 0.021 and 0.030 rad over the last 2 s at 2, 5 and 7.5 ms (0.045, 0.112, 0.168 w0); 0.057 rad
#: at 10 ms (0.225 w0), 0.16 at 12.5 ms and a catch at 12.7 s that falls at 20 ms (0.449 w0).
MAX_HELD_KICK = 0.2

#: The compensation's settings ahead of the friction law's parameters: ``(gain, ts, sigma0, sigma1,
#: sigma2+, sigma2-, memory slot, n)``, then the law's ``n`` parameters (:func:`friction_params`).
N_SETTINGS = 8


@njit
def lugre_estimate(g: np.ndarray, z0: float, v: float) -> tuple[float, float]:
    """``(z, tau_r_hat)``: the bristle state one sample ``ts`` on at the held velocity ``v``, and (2.30).

    ``g`` is the settings vector (:data:`N_SETTINGS`, then the law's parameters); ``z`` follows the exact
    update of (2.28) (:func:`~furuta_pin.plant.friction.friction_z_step`), ``tau_r_hat = sigma0 z +
    sigma1 dz/dt + sigma2 v`` with ``dz/dt`` the sample's mean rate and ``sigma2`` on the side of ``v``.
    """
    ts = g[1]
    n = int(g[7])
    z = friction_z_step(g[N_SETTINGS : N_SETTINGS + n], z0, v, ts)
    z_dot = (z - z0) / ts
    s2 = g[4] if v >= 0.0 else g[5]
    return z, g[2] * z + g[3] * z_dot + s2 * v


def held_kick(model: FurutaModel, friction: LuGreParams, ts: float) -> float:
    """``tau_c ts / (M11 - M12^2/M22)`` at the upright in units of ``w0``: the arm-rate change of a held error.

    Between two samples the LuGre friction crosses from ``+tau_c`` to ``-tau_c`` within
    microseconds at a rate reversal, while the compensation holds the value of the last sample:
    the arm receives a Coulomb-level torque error for up to one period.
    """
    from furuta_pin.controllers.scales import RigScales

    scales = RigScales.of(model, ts)
    tau_c = max(abs(float(t)) for t in np.atleast_1d(friction.tau_c))
    return tau_c * ts / scales.arm_inertia_up / scales.w0


#: A kernel law ``law(prm, mem, t, a, p, da, dp) -> u`` (see :mod:`.kernel`).
Law = Callable[..., float]

_COMPOSED: dict[Law, Law] = {}


def compensated_law(inner: Law) -> Law:
    """The compensation on the measured rate around a torque kernel (compiled once per inner law).

    Its parameters are the settings of :func:`lugre_estimate`, then the inner kernel's; ``z`` and the
    estimate are kept in ``mem[slot]``, ``mem[slot + 1]``, after the inner kernel's memory.
    """
    if inner not in _COMPOSED:

        def law(
            prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float
        ) -> float:
            start = N_SETTINGS + int(prm[7])
            u = inner(prm[start:], mem, t, a, p, va, vp)
            slot = int(prm[6])
            z, estimate = lugre_estimate(prm, mem[slot], va)
            mem[slot] = z
            mem[slot + 1] = estimate
            return float(u + prm[0] * estimate)

        _COMPOSED[inner] = compile_composed(law)
    return _COMPOSED[inner]


class FrictionCompensated(Wrapper):
    """Wrap a controller with LuGre friction compensation on the arm.

    Args:
        inner: any :class:`~furuta_pin.controllers.base.Controller`.
        friction: the estimated LuGre parameters.
        ts: the control sample period [s].
        gain: fraction of the estimate that is added (1 = full compensation).
        observer: a state observer with the arm's LuGre law, which then replaces the LuGre
            observer on the measured rate (``None``: the measured state as it comes).

    Attributes:
        estimate: the last friction estimate [N m].
    """

    def __init__(
        self,
        inner: Controller,
        friction: LuGreParams,
        ts: float,
        gain: float = 1.0,
        observer: StateObserver | None = None,
    ) -> None:
        if not isinstance(inner, Controller):
            raise ControllerError(f"FrictionCompensated needs a Controller, got {type(inner).__name__}")
        if not (math.isfinite(ts) and ts > 0.0):
            raise ControllerError(f"FrictionCompensated field 'ts' must be > 0 s, got {ts!r}")
        if not (math.isfinite(gain) and gain >= 0.0):
            raise ControllerError(f"FrictionCompensated field 'gain' must be >= 0, got {gain!r}")
        if observer is not None and not (
            isinstance(observer, StateObserver) and observer.friction is not None
        ):
            raise ControllerError(
                "FrictionCompensated field 'observer' must be a StateObserver with a LuGre law, "
                f"got {type(observer).__name__}"
            )
        self.inner = inner
        self.friction = friction
        self.ts = float(ts)
        self.gain = float(gain)
        self.observer = observer
        self.name = f"{inner.name}+lugre" + ("+observer" if observer is not None else "")
        # a law that plans on a model of the arm (optimal, NMPC) must leave out what is compensated
        tell = getattr(innermost(inner), "compensate_arm_friction", None)
        if callable(tell) and gain > 0.0:
            tell()
        self.z = 0.0
        self.estimate = 0.0
        self._u = 0.0
        self._live: LiveKernel | None | bool = False  # the kernel run from Python (False: not built yet)

    @classmethod
    def with_observer(
        cls,
        inner: Controller,
        model: FurutaModel,
        friction: LuGreParams,
        ts: float,
        quantise: bool = True,
        **config: object,
    ) -> FrictionCompensated:
        """Compensation through the :class:`StateObserver` tuned for the model's rig encoders.

        Args:
            inner: the controller.
            model: the model of a rig preset (its encoders and torque limit tune the observer).
            friction: the estimated LuGre law (the observer's and the compensation's).
            ts: the control sample period [s].
            quantise: the encoders quantise the angles (else exact angles).
            **config: other :class:`ObserverConfig` fields (``accel_std``, ``bristle_std``).

        Raises:
            ControllerError: ``ts`` too long for the friction (:func:`held_kick` above :data:`MAX_HELD_KICK`).
        """
        kick = held_kick(model, friction, ts)
        if kick > MAX_HELD_KICK:
            longest = ts * MAX_HELD_KICK / kick
            raise ControllerError(
                f"LuGre compensation at ts = {ts:g} s: a Coulomb-level error held one sample changes the arm "
                f"rate by tau_c ts / (M11 - M12^2/M22) = {kick:.3g} w0, above the {MAX_HELD_KICK:g} w0 under "
                f"which the compensated balance holds; use a sample period of at most {longest:.2g} s"
            )
        observer = StateObserver(model, ts, ObserverConfig.for_rig(model, quantise, **config), friction)
        return cls(inner, friction, ts, observer=observer)

    def reset(self) -> None:
        """Reset the inner controller and the observer."""
        super().reset()
        self.z = 0.0
        self.estimate = 0.0
        self._u = 0.0
        self._live = False  # the observer's kernel, built at the first call
        if self.observer is not None:
            self.observer.reset()

    def _settings(self, slot: int = 0) -> np.ndarray:
        """The settings of :func:`lugre_estimate` (the memory ``slot`` of a kernel)."""
        fr = self.friction
        law = friction_params(fr, 0, True)
        s2p, s2n = fr.sigma2  # type: ignore[misc]  # a Pair after __post_init__
        head = (self.gain, self.ts, fr.sigma0, fr.sigma1, s2p, s2n, float(slot), float(law.size))
        return np.concatenate((head, law))

    def observe(self, v: float) -> float:
        """Advance the observer by one sample at the measured velocity ``v``; the estimate [N m]."""
        z, estimate = lugre_estimate(self._settings(), self.z, float(v))
        self.z, self.estimate = float(z), float(estimate)
        return self.estimate

    def kernel(self) -> Kernel | None:
        """The compensation on the measured rate as one kernel around the inner one (:func:`compensated_law`).

        With an :attr:`observer`, the observer's update and the compensation at its estimate around the
        inner kernel (:func:`~furuta_pin.controllers.velocity_observer.observed_compensation_law`).
        ``None`` without an inner kernel (or on the observer's Pinocchio path).
        """
        if self.observer is not None:
            return self._observer_kernel(self.observer)
        inner = kernel_of(self.inner)
        if inner is None:
            return None

        def restore(m: np.ndarray) -> None:
            self.z, self.estimate = float(m[0]), float(m[1])

        extra = np.array((self.z, self.estimate))
        return wrap_kernel(inner, compensated_law(inner.law), self._settings, extra, restore, self.name)

    def _explain(self, t: float) -> object:
        """The inner controller's own call on the observer's estimate (it names why its law is undefined)."""
        s_hat = self.observer.s_hat if self.observer is not None else None
        return None if s_hat is None else self.inner(t, s_hat[:4].copy())

    def _observer_kernel(self, observer: StateObserver) -> Kernel | None:
        def restore(tail: np.ndarray) -> None:
            self._u, self.z, self.estimate = float(tail[0]), float(tail[1]), float(tail[2])

        tail = np.array((self._u, self.z, self.estimate))
        return observer_kernel(
            observer, self.inner, observed_compensation_law, self.gain, tail, restore, self.name
        )

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Inner torque plus the friction estimate [N m]."""
        if self.observer is None:
            u = float(self.inner(t, x))
            return u + self.gain * self.observe(float(x[2]))
        if self._live is False:  # the class runs the kernel the compiled loop runs (one law)
            kern = self._observer_kernel(self.observer)
            self._live = LiveKernel(kern, self._explain) if kern is not None else None
        if isinstance(self._live, LiveKernel):
            return self._live(t, x)
        x_hat = self.observer.update(np.asarray(x)[:2], self._u)
        self.z = float(self.observer.s_hat[4])  # type: ignore[index]  # the augmented observer has s_hat
        self.estimate = self.observer.friction_torque()
        u = float(self.inner(t, x_hat)) + self.gain * self.estimate
        self._u = self.observer.clip(u)
        return u
