"""Linear stabiliser designs about the upright, as a table of methods, with their analysis.

:func:`design` linearises a model (``furuta_pin.model.linear.linearise``), looks the
method up in :data:`METHODS` and returns a JSON-ready record: ``A``, ``B``, the
open-loop poles, the gain ``K`` (``u = -K x``, package state order), the
closed-loop poles, the margins and, with a sample period, the Table 15.4 bound
(15.27)-(15.31). Each method is one function ``(A, B, request) -> (K, extra)``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from furuta_pin.errors import DesignError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import (
    Margins,
    check_controllable,
    check_weights,
    discrete_loop_margins,
    dlqr_gain,
    flat_constants,
    linearise,
    loop_margins,
    lqr_gain,
    lqrd,
    sampling_limit,
    unstable_pole,
    zoh,
)

__all__ = ["METHODS", "DesignRequest", "default_weights", "design"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class DesignRequest:
    """What a design method is asked for (every field optional but the method's own).

    Attributes:
        ts: sample period [s] (``None``: continuous design).
        Q: diagonal (``n`` entries) or full (``n*n``) state weight.
        R: input weight, one number.
        poles: closed-loop poles [1/s] for placement.
        flat: ``(kv, beta, kd, kp)`` of the flatness design (Table 15.2).
    """

    ts: float | None = None  # [s]
    Q: tuple[float, ...] | None = None
    R: tuple[float, ...] | None = None
    poles: tuple[complex, ...] | None = None
    flat: tuple[float, ...] | None = None


Gain = tuple[np.ndarray, dict[str, Any]]


def _weights(req: DesignRequest, n: int) -> tuple[np.ndarray, np.ndarray]:
    Qv = [1.0] * n if req.Q is None else list(req.Q)
    Rv = [1.0] if req.R is None else list(req.R)
    if len(Qv) not in (n, n * n):
        raise DesignError(f"Q must hold {n} diagonal entries (or {n * n} for the full matrix), got {len(Qv)}")
    if len(Rv) != 1:
        raise DesignError(f"R must be one number (single input), got {len(Rv)}")
    Qm = np.diag(Qv) if len(Qv) == n else np.array(Qv).reshape(n, n)
    return check_weights(Qm, np.array([[Rv[0]]]), n, 1)


def _lqr(A: np.ndarray, B: np.ndarray, req: DesignRequest) -> Gain:
    K, _ = lqr_gain(A, B, *_weights(req, 4))
    return K, {}


def _dlqr(A: np.ndarray, B: np.ndarray, req: DesignRequest) -> Gain:
    assert req.ts is not None  # the table marks dlqr discrete
    K, _ = dlqr_gain(*zoh(A, B, req.ts), *_weights(req, 4))
    return K, {}


def _lqrd(A: np.ndarray, B: np.ndarray, req: DesignRequest) -> Gain:
    assert req.ts is not None
    K, _ = lqrd(A, B, *_weights(req, 4), req.ts)
    return K, {}


def _lqi(A: np.ndarray, B: np.ndarray, req: DesignRequest) -> Gain:
    from furuta_pin.controllers.lqi import lqi_gain

    assert req.ts is not None
    K5, _ = lqi_gain(A, B, *_weights(req, 5), req.ts)
    return K5[None, :], {}


def _place(A: np.ndarray, B: np.ndarray, req: DesignRequest) -> Gain:
    from furuta_pin.controllers.pole_placement import check_poles, place_gain

    if req.poles is None:
        raise DesignError("pole placement needs four closed-loop poles")
    p = check_poles(list(req.poles), 4)
    if req.ts is None:
        return place_gain(A, B, p), {}
    K = place_gain(*zoh(A, B, req.ts), np.exp(p * req.ts))
    return K, {"designed_as": "discrete (z = exp(s ts) on the zero-order-hold model)"}


def _flat(A: np.ndarray, B: np.ndarray, req: DesignRequest) -> Gain:
    from furuta_pin.controllers.flatness import FlatnessController

    if req.flat is None or len(req.flat) != 4:
        raise DesignError("the flatness design needs four gains kv, beta, kd, kp (Table 15.2)")
    fc = flat_constants(A, B)
    K = FlatnessController.from_gains(fc, *req.flat).K[None, :]
    return K, {"flat": {"a": fc.a, "b": fc.b, "c": fc.c, "d": fc.d, "h": fc.h, "d(a+bh)": fc.gain}}


@dataclass(frozen=True)
class Method:
    """One row of the design table: the gain law, its state size and whether it is sampled."""

    gain: Callable[[np.ndarray, np.ndarray, DesignRequest], Gain]
    n: int  # state size of the design (5 for the arm-angle integral)
    discrete: bool  # designed on the sampled plant; needs a sample period


METHODS: Mapping[str, Method] = MappingProxyType(
    {
        "lqr": Method(_lqr, 4, False),
        "dlqr": Method(_dlqr, 4, True),
        "lqrd": Method(_lqrd, 4, True),
        "lqi": Method(_lqi, 5, True),
        "flat": Method(_flat, 4, False),
        "place": Method(_place, 4, False),
    }
)


def _pairs(values: np.ndarray) -> list[list[float]]:
    return [
        [float(np.real(z)), float(np.imag(z))] for z in np.sort_complex(np.asarray(values, dtype=complex))
    ]


def _finite(value: float | None) -> float | None:
    """JSON has no inf or nan: those become ``null``."""
    return None if value is None or not math.isfinite(value) else float(value)


def _margins_dict(m: Margins) -> dict[str, float | None]:
    return {
        "gain_margin": _finite(m.gain_margin),
        "gain_margin_lower": _finite(m.gain_margin_lower),
        "phase_margin_deg": _finite(m.phase_margin_deg),
        "gain_crossover": _finite(m.gain_crossover),
        "stability_margin": _finite(m.stability_margin),
        "delay_margin": _finite(m.delay_margin),
        "ts": m.ts,
    }


def rig_name(model: FurutaModel) -> str:
    """The preset's name, or the URDF path of a model loaded from a file."""
    return model.rig.name if model.rig is not None else str(model.description.source)


def _closed_loop(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, method: str, ts: float | None
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if method == "lqi":
        from furuta_pin.controllers.lqi import augmented_discrete

        assert ts is not None
        Ad5, Bd5 = augmented_discrete(A, B, ts)
        z = np.linalg.eigvals(Ad5 - Bd5 @ K)
        out["closed_loop_poles"] = _pairs(np.log(z.astype(complex)) / ts)
        out["closed_loop_poles_z"] = _pairs(z)
        out["margins_discrete"] = _margins_dict(discrete_loop_margins(Ad5, Bd5, K, ts))
        return out
    if ts is not None and (METHODS[method].discrete or method == "place"):
        Ad, Bd = zoh(A, B, ts)
        z = np.linalg.eigvals(Ad - Bd @ K)
        out["closed_loop_poles"] = _pairs(np.log(z.astype(complex)) / ts)
    else:
        out["closed_loop_poles"] = _pairs(np.linalg.eigvals(A - B @ K))
        out["margins"] = _margins_dict(loop_margins(A, B, K))
    if ts is not None:
        Ad, Bd = zoh(A, B, ts)
        out["closed_loop_poles_z"] = _pairs(np.linalg.eigvals(Ad - Bd @ K))
        out["margins_discrete"] = _margins_dict(loop_margins(A, B, K, ts))
    return out


def default_weights(model: FurutaModel, ts: float | None, n: int = 4) -> tuple[list[float], list[float]]:
    """Bryson's rule in the rig's units: the diagonal of ``Q`` and ``R`` (see :func:`bryson_weights`).

    The fifth entry of an LQI (the arm-angle integral) allows the arm's excursion held for one
    natural period of the pendulum, ``(1 rad) (2 pi / w0)``.
    """
    from furuta_pin.controllers.lqr import BRYSON_ANGLES, bryson_weights
    from furuta_pin.controllers.scales import RigScales

    scales = RigScales.of(model, ts=ts, torque_limit=None)
    Qm, R = bryson_weights(scales)
    q = [float(v) for v in np.diag(Qm)]
    if n == 5:
        q.append(1.0 / (BRYSON_ANGLES[0] * scales.period) ** 2)
    return q, [float(R)]


def design(
    model: FurutaModel,
    method: str,
    *,
    ts: float | None = None,
    Q: list[float] | None = None,
    R: list[float] | None = None,
    poles: list[complex] | None = None,
    flat: list[float] | None = None,
) -> dict[str, Any]:
    """Design a gain for ``model`` about the upright and analyse it; returns a JSON-ready dict.

    Without ``Q`` and ``R`` the LQR family takes :func:`default_weights` (Bryson's rule in the
    rig's units, ``weights.rule = "bryson"``); a given ``Q`` without ``R`` keeps ``R = 1``.

    Keys: ``rig``, ``inertia_model``, ``method``, ``ts``, ``state``, ``weights``, ``A``, ``B``,
    ``open_loop_poles``, ``K``, ``closed_loop_poles``, and with ``ts``
    ``closed_loop_poles_z``, ``margins_discrete`` and ``sampling_limit``; ``margins``
    (continuous loop) for the continuous methods; ``flat`` for ``flat``.

    Raises:
        DesignError: an unknown method, bad weights, poles or ``ts``; a rig that is not controllable.
    """
    if method not in METHODS:
        raise DesignError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    row = METHODS[method]
    if ts is not None and not (math.isfinite(ts) and ts > 0.0):
        raise DesignError(f"the sample period ts must be > 0 [s], got {ts!r}")
    if ts is None and row.discrete:
        if model.rig is None:
            raise DesignError(
                f"a sample period ts is required for method {method} on a rig loaded from a URDF"
            )
        ts = float(model.rig.ts)
    A, B = linearise(model)
    check_controllable(A, B, f"the upright linearisation of {rig_name(model)}")
    weights = "given"
    if Q is None and R is None and method in ("lqr", "dlqr", "lqrd", "lqi"):
        Q, R = default_weights(model, ts, row.n)
        weights = "bryson"
    req = DesignRequest(
        ts=ts,
        Q=None if Q is None else tuple(Q),
        R=None if R is None else tuple(R),
        poles=None if poles is None else tuple(poles),
        flat=None if flat is None else tuple(flat),
    )
    out: dict[str, Any] = {
        "rig": rig_name(model),
        "inertia_model": model.inertia_model,
        "method": method,
        "ts": ts,
        "state": ["theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend"]
        + (["int_theta_arm"] if row.n == 5 else []),
        "A": A.tolist(),
        "B": B.reshape(-1).tolist(),
        "open_loop_poles": _pairs(np.linalg.eigvals(A)),
    }
    if req.Q is not None or req.R is not None:
        out["weights"] = {"rule": weights, "Q": list(req.Q or ()), "R": list(req.R or (1.0,))}
    K, extra = row.gain(A, B, req)
    out.update(extra)
    K = np.asarray(K, dtype=float).reshape(1, -1)
    out["K"] = K.reshape(-1).tolist()
    out.update(_closed_loop(A, B, K, method, ts))
    if ts is not None:
        lim = sampling_limit(unstable_pole(A), ts)
        out["sampling_limit"] = {
            "omega_s": lim.omega_s,
            "omega_a": lim.omega_a,
            "s_min": lim.s_min,
            "r": lim.r,
            "phase_margin_deg": lim.phase_margin_deg,
        }
    stable = max(pr[0] for pr in out["closed_loop_poles"]) < 0.0
    out["stable"] = bool(stable)
    if "closed_loop_poles_z" in out:
        out["stable_sampled"] = bool(max(math.hypot(*pr) for pr in out["closed_loop_poles_z"]) < 1.0)
        stable = stable and out["stable_sampled"]
    logger.debug("design %s on %s: stable %s", method, out["rig"], stable)
    return out
