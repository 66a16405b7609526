"""The identified model as files: ``DIR/model.urdf`` and ``DIR/effects.json``.

``identify LOG --save-model DIR`` writes them; ``sim --model DIR``, ``design --model DIR``
and ``identify LOG2 --model DIR --validate`` read them (:func:`load_saved_model`).

``model.urdf`` is the URDF the identification was given with the two moving links'
``<inertial>`` replaced by the refitted ones. The fit determines only the base
parameters ``beta = G pi`` (:mod:`.base_params`); the standard parameters ``pi`` are
the URDF's plus the smallest change that gives ``beta``
(:func:`~.base_params.standard_from_base`). That ``pi`` need not be physical: each
link's *pseudo-inertia*

    J = [[tr(I)/2 1 - I, h], [h^T, m]]   (I about the link origin, h = m c),

must be positive definite (a positive mass with a density behind it; Wensing et al.
2017). :func:`project_consistent` moves ``pi`` only along the null space of ``G``,
the directions that no motion of the rig can reveal, to the nearest ``pi`` whose two
pseudo-inertias have their smallest eigenvalue at least :data:`PSD_MARGIN` of their
largest, or, when the URDF given is itself only semi-definite (the presets' thin rods
are line masses), at least the URDF's own. Because the move is in the null space, ``G pi`` and so every joint torque
the model predicts are unchanged; a test checks ``G pi`` before and after to
rounding. When no such ``pi`` exists (the base parameters themselves are not
physical), saving raises :class:`~furuta_pin.errors.DataError` rather than writing an
inconsistent URDF. The two moving joints' ``<dynamics>`` are removed (the identified
effects are the model's whole friction; ``effects.json`` lists what was removed).

``effects.json`` (format ``furuta_pin.identified_model``, version 1) lists each effect
with its parameters, their standard errors (:mod:`.uncertainty`) and units, the
linear coefficients and nonlinear settings that reproduce its torque exactly, and
the log's sample period. A candidate effect (:mod:`.candidate`) is saved with its
expression.
"""

from __future__ import annotations

import json
import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from furuta_pin.errors import DataError
from furuta_pin.files import check_output_dir
from furuta_pin.identify.base_params import BaseParameters, standard_from_base
from furuta_pin.identify.candidate import CandidateEffect
from furuta_pin.identify.data import sample_period
from furuta_pin.identify.effects import Effect, SimContext, registry
from furuta_pin.identify.effects.base import compose_components
from furuta_pin.identify.fit import Active
from furuta_pin.model.declared import declared
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.plant.base import PlantComponent
from furuta_pin.validate import require_number

__all__ = [
    "EFFECTS_FILE",
    "FORMAT",
    "MODEL_FILE",
    "UNITS",
    "SavedEffect",
    "SavedModel",
    "base_units",
    "load_saved_model",
    "project_consistent",
    "pseudo_inertia",
    "write_saved_model",
]

logger = logging.getLogger(__name__)

FORMAT = "furuta_pin.identified_model"
VERSION = 1
MODEL_FILE = "model.urdf"
EFFECTS_FILE = "effects.json"
PSD_MARGIN = 1e-6  # [-] smallest pseudo-inertia eigenvalue relative to its largest after the projection
MAX_ITERATIONS = 2000  # [-] of the alternating projections
BASE_RTOL = 1e-6  # [-] relative change of a base parameter the projection may leave
ROUNDING = 1e-12  # [-] relative eigenvalue taken as zero (a line mass's semi-definite pseudo-inertia)

#: Units of every library effect's parameters.
UNITS: dict[str, dict[str, str]] = {
    "viscous_arm": {"b": "N m s/rad"},
    "coulomb_arm": {"tau_pos": "N m", "tau_neg": "N m"},
    "lugre_arm": {"sigma0": "N m/rad", "sigma1": "N m s/rad", "tau_c": "N m", "tau_s": "N m", "v_s": "rad/s"},
    "viscous_pendulum": {"b": "N m s/rad"},
    "torque_gain": {"gain": "-"},
    "input_delay": {"samples": "samples", "seconds": "s"},
    "arm_spring": {"k": "N m/rad", "theta_rest": "rad"},
    "pendulum_offset": {"offset": "rad"},
    "base_tilt": {"tilt_x": "-", "tilt_y": "-", "tilt": "rad"},
    "motor_electrical": {"te": "s", "b_emf": "N m s/rad", "inductance": "H"},
}


#: Unit of each of Pinocchio's 10 dynamic parameters of a link (``STANDARD_NAMES``' fields).
_STANDARD_UNITS = {"m": "kg", "mcx": "kg m", "mcy": "kg m", "mcz": "kg m"}


def base_units(bp: BaseParameters) -> dict[str, str]:
    """The unit of each base parameter, keyed by its combination (``base_parameters`` of effects.json).

    ``beta_i = pi_b[i] + sum_j K_ij pi_d[j]`` (:func:`~.base_params.base_parameters`) is in the
    unit of its independent standard parameter ``pi_b[i]`` (``bp.names[i]``): a mass in kg, a
    first moment ``m c`` in kg m, an inertia about the link origin in kg m^2.
    """
    return {
        combo: _STANDARD_UNITS.get(name.split(".", 1)[1], "kg m^2")
        for combo, name in zip(bp.combos, bp.names)
    }


def pseudo_inertia(dyn: np.ndarray) -> np.ndarray:
    """The 4x4 pseudo-inertia of Pinocchio's 10 dynamic parameters ``(m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``.

    ``I`` is about the link origin (Pinocchio's convention).
    """
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (float(x) for x in dyn)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = (hx, hy, hz)
    J[3, 3] = m
    return J


def _from_pseudo(J: np.ndarray) -> np.ndarray:
    """Pinocchio's 10 dynamic parameters of a pseudo-inertia (the inverse of :func:`pseudo_inertia`)."""
    sigma = J[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    h = J[:3, 3]
    return np.array(
        [
            J[3, 3],
            *h,
            inertia[0, 0],
            inertia[0, 1],
            inertia[1, 1],
            inertia[0, 2],
            inertia[1, 2],
            inertia[2, 2],
        ]
    )


def _margins(pi: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Smallest eigenvalue of each link's pseudo-inertia, relative to ``scale`` (the nominal's largest)."""
    return np.array(
        [np.linalg.eigvalsh(pseudo_inertia(pi[10 * k : 10 * k + 10]))[0] / scale[k] for k in (0, 1)]
    )


def project_consistent(
    bp: BaseParameters, pi: np.ndarray, pi_nominal: np.ndarray, beta_se: np.ndarray | None = None
) -> tuple[np.ndarray, bool]:
    """The standard parameters nearest ``pi`` with the same base parameters and positive-definite pseudo-inertias.

    When the base parameters themselves admit no consistent inertias (a fit within its noise of
    a line-mass rod, whose true pseudo-inertia is on the boundary of the physical set) and
    ``beta_se`` is given, the base parameters move to the nearest consistent ones in their
    standard errors (:func:`_nearest_consistent_base`), accepted when that move is within the
    fit's 95 % confidence region.

    Args:
        bp: the base parameters' map ``G``.
        pi: the standard parameters to project.
        pi_nominal: the URDF's (its margins bound the projection's).
        beta_se: the fitted base parameters' standard errors (0: held at the URDF's), or ``None``.

    Returns:
        ``(pi_projected, moved)``.

    Raises:
        DataError: no such parameters exist in the null space of ``G`` (nor, with ``beta_se``,
            within the confidence region).
    """
    scale = np.array(
        [np.linalg.eigvalsh(pseudo_inertia(pi_nominal[10 * k : 10 * k + 10]))[-1] for k in (0, 1)]
    )
    # no stricter than the URDF given: its rods are line masses (semi-definite pseudo-inertia)
    need = np.minimum(PSD_MARGIN, _margins(pi_nominal, scale)) - ROUNDING
    if np.all(_margins(pi, scale) >= need):
        return pi.copy(), False
    beta = bp.G @ pi
    bscale = np.maximum(np.abs(beta), 1e-9 * np.max(np.abs(beta)))
    # Dykstra's alternating projections in one inner product, the Frobenius norm of the pseudo-inertias
    # (both projections orthogonal in it): onto the PSD cones and onto the fibre {G pi = beta}
    A = np.zeros((32, 20))
    for i in range(20):
        e = np.zeros(20)
        e[i] = 1.0
        k = i // 10
        A[16 * k : 16 * k + 16, i] = pseudo_inertia(e[10 * k : 10 * k + 10]).ravel()
    Minv = np.linalg.inv(A.T @ A)
    P = Minv @ bp.G.T @ np.linalg.pinv(bp.G @ Minv @ bp.G.T)

    def to_fibre(z: np.ndarray) -> np.ndarray:
        moved: np.ndarray = z + P @ (beta - bp.G @ z)
        return moved

    def to_cone(y: np.ndarray) -> np.ndarray:
        z: np.ndarray = y.copy()
        for k in (0, 1):
            ev, V = np.linalg.eigh(pseudo_inertia(y[10 * k : 10 * k + 10]))
            floor = max(float(need[k]), 0.0) * scale[k]
            z[10 * k : 10 * k + 10] = _from_pseudo((V * np.maximum(ev, floor)) @ V.T)
        return z

    x = pi.copy()
    corr = np.zeros(20)
    for _ in range(MAX_ITERATIONS):
        z = to_cone(x + corr)
        corr = x + corr - z
        x = to_fibre(z)
        if np.all(_margins(x, scale) >= need) and np.max(np.abs(bp.G @ x - beta) / bscale) <= BASE_RTOL:
            break
    # end in the cone (exactly consistent); the base parameters then move by the remaining gap only
    out = to_cone(x)
    change = float(np.max(np.abs(bp.G @ out - beta))) / float(np.max(np.abs(beta)))
    if change > BASE_RTOL:
        # Dykstra crawls when the fibre only touches the cone (a line-mass URDF: semi-definite
        # pseudo-inertias); solve the same nearest-point problem in the fibre's own coordinates
        out = _nearest_in_fibre(bp, pi, x, A, need, scale)
        change = float(np.max(np.abs(bp.G @ out - beta))) / float(np.max(np.abs(beta)))
    if (change > BASE_RTOL or not np.all(_margins(out, scale) >= need)) and beta_se is not None:
        return _nearest_consistent_base(bp, beta, np.asarray(beta_se, dtype=float), pi, A, need, scale), True
    if change > BASE_RTOL:
        raise DataError(
            "the projection of the refitted inertias to physically consistent ones (positive semi-definite "
            f"pseudo-inertia) did not converge: it would change the base parameters by {change:.2g} of the "
            "largest; the model is not saved"
        )
    if not np.all(_margins(out, scale) >= need):
        raise DataError(
            "the refitted base parameters admit no physically consistent inertias (positive-definite "
            f"pseudo-inertia); smallest relative eigenvalues {_margins(out, scale).tolist()}"
        )
    return out, True


#: Confidence of the region inside which the base parameters may move to consistent inertias [-].
BASE_CONFIDENCE = 0.95
#: A base parameter whose standard error is below this of the largest base parameter is held [-].
HELD_SE = 1e-9
#: Relative pseudo-inertia eigenvalue aimed at above the margin by the move in standard errors [-].
SLACK = 1e-9


def _free(se: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Indices of the base parameters the fit moves: standard error at least :data:`HELD_SE` of the largest."""
    out: np.ndarray = np.flatnonzero(np.asarray(se) > HELD_SE * np.max(np.abs(beta)))
    return out


def _nearest_consistent_base(
    bp: BaseParameters,
    beta: np.ndarray,
    se: np.ndarray,
    pi: np.ndarray,
    A: np.ndarray,
    need: np.ndarray,
    scale: np.ndarray,
) -> np.ndarray:
    """Consistent standard parameters whose base parameters are nearest ``beta`` in standard errors.

    ``pi`` has ``G pi = beta``. The parameters are written ``pi + R (se u) + N y`` (``R`` a right
    inverse of ``G``, ``N`` its null space), so that ``u`` is the base parameters' move in
    standard errors; SLSQP minimises ``|u|^2`` with both pseudo-inertia margins at least
    ``need``. ``A`` maps ``pi`` to the two pseudo-inertias, raveled (:func:`project_consistent`):
    each eigenvalue's gradient is ``v^T (dJ / dpi) v``. A held combination (``se_i`` below :data:`HELD_SE` of the largest base parameter)
    does not move.

    Raises:
        DataError: the nearest consistent base parameters lie outside the fit's
            :data:`BASE_CONFIDENCE` region (chi-square with one degree of freedom per free combination).
    """
    from scipy.linalg import null_space
    from scipy.optimize import minimize
    from scipy.stats import chi2

    free = _free(se, beta)
    R = np.linalg.pinv(bp.G)[:, free] * se[free]
    N = null_space(bp.G)
    N = N * (float(np.max(np.abs(pi))) or 1.0)
    k = free.size
    target = np.maximum(need, 0.0) + SLACK  # inside the set by more than the optimiser's constraint tolerance
    gain = 1.0 / max(float(np.max(np.abs(_margins(pi, scale)))), PSD_MARGIN)

    T = np.hstack((R, N))  # d pi / d v

    def at(v: np.ndarray) -> np.ndarray:
        x: np.ndarray = pi + T @ v
        return x

    def eig(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every eigenvalue of both pseudo-inertias relative to their scale, less the target, and its Jacobian."""
        x = at(v)
        vals, jac = [], []
        for link in (0, 1):
            ev, V = np.linalg.eigh(pseudo_inertia(x[10 * link : 10 * link + 10]))
            dJ = A[16 * link : 16 * link + 16].reshape(4, 4, 20)  # J is linear in pi
            d = np.einsum("ij,ikn,kj->jn", V, dJ, V)  # v^T (dJ / dpi) v per eigenvector
            vals.append(ev / scale[link] - target[link])
            jac.append(d / scale[link])
        return gain * np.concatenate(vals), gain * np.vstack(jac) @ T

    res = minimize(
        lambda v: float(v[:k] @ v[:k]),
        np.zeros(T.shape[1]),
        jac=lambda v: np.concatenate((2.0 * v[:k], np.zeros(N.shape[1]))),
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda v: eig(v)[0], "jac": lambda v: eig(v)[1]}],
        options={"maxiter": 500, "ftol": 1e-12},
    )
    out = at(res.x)
    z = (bp.G @ out - beta)[free] / se[free]
    bound = float(chi2.ppf(BASE_CONFIDENCE, k))
    if not np.all(_margins(out, scale) >= need) or float(z @ z) > bound:
        raise DataError(
            "the refitted base parameters admit no physically consistent inertias (positive-definite "
            f"pseudo-inertia) within their {BASE_CONFIDENCE:.0%} confidence region: the nearest consistent ones "
            f"are {float(np.sqrt(z @ z)):.3g} standard errors away (bound {np.sqrt(bound):.3g}); the model is not saved"
        )
    logger.info("base parameters moved by %.3g standard errors to consistent inertias", float(np.sqrt(z @ z)))
    return out


def _nearest_in_fibre(
    bp: BaseParameters, pi: np.ndarray, start: np.ndarray, A: np.ndarray, need: np.ndarray, scale: np.ndarray
) -> np.ndarray:
    """``pi + N y`` nearest ``pi`` (pseudo-inertia Frobenius norm) with both margins at least ``need``.

    ``N`` spans the null space of ``G``, so ``G pi`` is unchanged exactly; SLSQP from the
    alternating projections' last point, the margins (smallest pseudo-inertia eigenvalues)
    as inequality constraints. Returns the best point found, consistent or not (the caller checks).
    """
    from scipy.linalg import null_space
    from scipy.optimize import minimize

    N = null_space(bp.G)
    AN = A @ N
    norm = float(np.max(np.abs(AN))) or 1.0
    y0 = np.linalg.lstsq(N, start - pi, rcond=None)[0]
    target = np.maximum(need, 0.0)

    def margins(y: np.ndarray) -> np.ndarray:
        gap: np.ndarray = _margins(pi + N @ y, scale) - target
        return gap

    res = minimize(
        lambda y: float(np.sum((AN @ y) ** 2)) / norm**2,
        y0,
        jac=lambda y: 2.0 * (AN.T @ (AN @ y)) / norm**2,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": margins}],
        options={"maxiter": 500, "ftol": 1e-14},
    )
    out: np.ndarray = pi + N @ res.x
    return out


def _set_inertial(link: ET.Element, dyn: np.ndarray) -> None:
    inertia = pin.Inertia.FromDynamicParameters(np.asarray(dyn, dtype=float))
    for old in link.findall("inertial"):
        link.remove(old)
    el = ET.SubElement(link, "inertial")
    c = np.asarray(inertia.lever)
    ET.SubElement(el, "origin", xyz=" ".join(f"{x:.12g}" for x in c), rpy="0 0 0")
    ET.SubElement(el, "mass", value=f"{inertia.mass:.12g}")
    Ic = np.asarray(inertia.inertia)
    ET.SubElement(
        el,
        "inertia",
        ixx=f"{Ic[0, 0]:.12g}",
        ixy=f"{Ic[0, 1]:.12g}",
        ixz=f"{Ic[0, 2]:.12g}",
        iyy=f"{Ic[1, 1]:.12g}",
        iyz=f"{Ic[1, 2]:.12g}",
        izz=f"{Ic[2, 2]:.12g}",
    )


NO_VELOCITY_LIMIT = 1e6  # [rad/s] written as <limit velocity> when the rig declares none (URDF requires one)


def rig_record(model: FurutaModel) -> dict[str, object]:
    """What the model declares about its rig beyond the bodies (:func:`~furuta_pin.model.declared.declared`).

    The torque limit (also written as the arm's ``<limit effort>``), the encoders' counts per
    revolution and the rig's own control period; ``None`` where nothing is declared.
    """
    d = declared(model)
    return {
        "name": model.rig.name if model.rig is not None else getattr(model, "rig_name", None),
        "torque_limit": None if math.isinf(d.torque_limit) else float(d.torque_limit),
        "counts_per_rev": None if d.counts_per_rev is None else [int(c) for c in d.counts_per_rev],
        "control_ts": d.ts,
    }


def _set_effort(root: ET.Element, joint: str, limit: float) -> None:
    """Write the torque limit as the arm joint's ``<limit effort>`` (kept velocity, else none declared)."""
    for j in root.findall("joint"):
        if j.get("name") == joint:
            el = j.find("limit")
            if el is None:
                el = ET.SubElement(j, "limit")
                el.set("velocity", f"{NO_VELOCITY_LIMIT:g}")
            el.set("effort", f"{limit:.12g}")


def _strip_dynamics(root: ET.Element, joints: dict[str, str]) -> dict[str, dict[str, float]]:
    """Remove the ``<dynamics>`` of the two moving joints; returns what was removed, per joint role.

    The identification fits every friction of the log itself and never reads the URDF's
    ``<dynamics damping friction>``, so the identified effects are the model's whole
    friction; kept, the declared values would be counted a second time by ``sim --model``.
    """
    removed: dict[str, dict[str, float]] = {}
    for j in root.findall("joint"):
        role = joints.get(str(j.get("name")))
        if role is None:
            continue
        for dyn in j.findall("dynamics"):
            removed[role] = {k: float(dyn.get(k, "0")) for k in ("damping", "friction")}
            j.remove(dyn)
    return removed


def _urdf_with(
    model: FurutaModel, pi: np.ndarray, torque_limit: float | None = None
) -> tuple[str, dict[str, dict[str, float]]]:
    """The model's URDF text with the arm's and pendulum's inertials set from ``pi``.

    Pinocchio lumps the massive links fixed to a joint's link into the joint's body;
    ``pi`` is that lumped body, so the inertials of such fixed links are removed. The two
    moving joints' ``<dynamics>`` are removed too (:func:`_strip_dynamics`); the second
    value returned lists them.
    """
    desc = model.description
    root = ET.fromstring(desc.xml)
    removed = _strip_dynamics(root, {desc.arm_joint: "arm", desc.pendulum_joint: "pendulum"})
    links = {el.get("name"): el for el in root.findall("link")}
    fixed_children: dict[str, list[str]] = {}
    for j in root.findall("joint"):
        if j.get("type") == "fixed":
            parent_el, child_el = j.find("parent"), j.find("child")
            if parent_el is not None and child_el is not None:
                fixed_children.setdefault(str(parent_el.get("link")), []).append(str(child_el.get("link")))
    for k, name in enumerate((desc.arm_link, desc.pendulum_link)):
        _set_inertial(links[name], pi[10 * k : 10 * k + 10])
        stack = list(fixed_children.get(name, []))
        while stack:
            below = stack.pop()
            for old in links[below].findall("inertial"):
                links[below].remove(old)
            stack += fixed_children.get(below, [])
    if torque_limit is not None:
        _set_effort(root, desc.arm_joint, torque_limit)
    return ET.tostring(root, encoding="unicode") + "\n", removed


@dataclass(frozen=True)
class SavedEffect:
    """One effect of a saved model.

    Attributes:
        effect: the library effect (or a candidate effect).
        params: its physical parameters.
        coeffs: the linear coefficients of its design.
        settings: its nonlinear settings.
    """

    effect: Effect
    params: dict[str, float]
    coeffs: np.ndarray
    settings: dict[str, float] = field(default_factory=dict)

    def active(self) -> Active:
        """The effect at its settings, for a fit."""
        return Active(self.effect, dict(self.settings))


@dataclass(frozen=True)
class SavedModel:
    """A loaded identified model.

    Attributes:
        folder: where it was read from.
        model: the refitted rigid-body model (level base; see :meth:`simulation_model`).
        effects: the effects with their parameters.
        ts: the sample period of the log it was identified on [s].
        meta: the rest of ``effects.json``.
        counts_per_rev: the rig's encoders (``effects.json`` field ``rig``), ``None`` if none declared.
        base_stderr: the refitted base parameters' standard errors by combination (field
            ``base_parameters_stderr``, 0 for one held at the URDF's), ``None`` in a file without them.
    """

    folder: Path
    model: FurutaModel
    effects: tuple[SavedEffect, ...]
    ts: float  # [s]
    meta: dict[str, object]
    counts_per_rev: tuple[int, int] | None = None  # [counts/rev] the rig's encoders, None if none declared
    base_stderr: dict[str, float] | None = None  # [units of base_parameters_units] by combination

    def simulation_model(self) -> FurutaModel:
        """The model with any identified base tilt applied to its gravity."""
        from furuta_pin.identify.simulate import tilt_gravity

        for e in self.effects:
            tilt = e.effect.gravity_tilt(e.params)
            if tilt is not None:
                out = FurutaModel(self.model.description, inertia_model=self.model.inertia_model)
                tilt_gravity(out, float(np.linalg.norm(self.model.pin_model.gravity.linear)), *tilt)
                out.data = out.pin_model.createData()
                return out
        return self.model

    def components(self, model: FurutaModel, ts: float) -> tuple[list[PlantComponent], list[str]]:
        """The plant components of a closed-loop run, and the effects left out (with why).

        The effects compose as in the identification's replays
        (:func:`~furuta_pin.identify.effects.base.compose_components`): the input delay is
        the plant's delay queue starting empty, the armature lag the plant's
        torque-commanded armature as the actuator. When the model itself declares a motor
        (a voltage drive), the declared armature runs and ``motor_electrical`` is left out.
        """
        from furuta_pin.model.declared import declared

        skipped: list[str] = []
        chosen = []
        for e in self.effects:
            if e.effect.name == "motor_electrical" and declared(model).motor is not None:
                skipped.append("motor_electrical (the model declares its motor, whose armature runs instead)")
                continue
            chosen.append((e.effect, e.params))
        sim = SimContext(model=model, tau=np.zeros(1), ts=ts, start=0, logged=False)
        return compose_components(chosen, sim), skipped


def _check_target(folder: Path, inputs: list[Path], overwrite: bool, allow: str) -> None:
    for p in inputs:
        if p.resolve() == folder.resolve():
            raise DataError(f"{folder}: the model folder would overwrite the log {p}")
    if folder.exists() and not folder.is_dir():
        raise DataError(f"{folder}: exists and is a file; the saved model needs a new folder")
    check_output_dir(
        folder, (MODEL_FILE, EFFECTS_FILE), inputs, label="saved model", overwrite=overwrite, allow=allow
    )


def check_save_target(
    folder: str | Path, inputs: list[str | Path], overwrite: bool = False, allow: str = "overwrite=True"
) -> None:
    """Raise DataError when saving into ``folder`` would replace a file (unless ``overwrite``) or an input."""
    _check_target(Path(folder), [Path(p) for p in inputs], overwrite, allow)


def write_saved_model(
    folder: str | Path,
    model: FurutaModel,
    bp: BaseParameters,
    beta: np.ndarray,
    effects: list[tuple[Active, np.ndarray, dict[str, float], dict[str, float | None]]],
    ts: float,
    source: str,
    inputs: list[str | Path] = (),  # type: ignore[assignment]  # an empty tuple as the immutable default
    overwrite: bool = False,
    log_t: np.ndarray | None = None,
    beta_se: np.ndarray | None = None,
) -> dict[str, Path]:
    """Write ``model.urdf`` and ``effects.json`` into ``folder`` (created); returns the two paths.

    Args:
        folder: the new folder (or an existing one without those two files).
        model: the nominal model the identification was given.
        bp: its base parameters.
        beta: the fitted base parameters.
        effects: per effect: ``(active, coeffs, params, standard errors)``.
        ts: the log's sample period [s].
        source: the log(s) it was identified on.
        inputs: input files that must never be overwritten.
        overwrite: replace an existing ``model.urdf`` and ``effects.json``.
        log_t: the log's sample times [s]; when given, the saved ``ts`` is their median
            interval rounded to the log's time resolution (:func:`.data.sample_period`).
        beta_se: the fitted base parameters' standard errors (0 for a combination held at the
            URDF's), written as ``base_parameters_stderr`` in the units ``base_parameters_units``;
            when given, base parameters that admit no consistent inertias may move inside their
            confidence region (:func:`project_consistent`), reported as ``base_parameter_change_se``.

    Raises:
        DataError: the folder would overwrite a file, or the inertias cannot be made consistent.
    """
    folder = Path(folder)
    _check_target(folder, [Path(p) for p in inputs], overwrite, "overwrite=True")
    pi_nom = model.inertial_parameters()
    pi = standard_from_base(bp, beta, pi_nom)
    pi_c, moved = project_consistent(bp, pi, pi_nom, beta_se)
    folder.mkdir(parents=True, exist_ok=True)
    urdf = folder / MODEL_FILE
    rig = rig_record(model)
    text, removed = _urdf_with(model, pi_c, rig["torque_limit"])  # type: ignore[arg-type]  # a float or None
    urdf.write_text(text, encoding="utf-8")
    if removed:
        logger.info(
            "the saved URDF drops the declared joint <dynamics> %s: the identified effects replace them",
            removed,
        )
    if log_t is not None:
        ts, resolution = sample_period(log_t)
        ts_rule = f"median time difference of the log, rounded to its time resolution {resolution:g} s"
    else:
        ts_rule = "as given to the writer"
    items = []
    for active, coeffs, params, se in effects:
        eff = active.effect
        units = UNITS.get(eff.name, {})
        entry: dict[str, object] = {
            "name": "candidate" if isinstance(eff, CandidateEffect) else eff.name,
            "params": {k: float(v) for k, v in params.items()},
            "stderr": {k: se.get(k) for k in params},
            "units": {
                k: units.get(k, "rad" if k == "phase" else "N m per unit of the expression") for k in params
            },
            "coefficients": [float(x) for x in coeffs],
            "settings": {k: float(v) for k, v in active.settings.items()},
            "model": eff.summary,
        }
        if isinstance(eff, CandidateEffect):
            entry["expression"] = eff.text
        items.append(entry)
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "source": source,
        "urdf": MODEL_FILE,
        "pendulum_zero": "hanging" if model.description.pendulum_offset else "upright",
        "gravity": [float(x) for x in model.pin_model.gravity.linear],
        "ts": float(ts),
        "ts_rule": ts_rule,
        "rig": rig,
        "base_parameters": {c: float(b) for c, b in zip(bp.combos, beta)},
        **(
            {}
            if beta_se is None
            else {"base_parameters_stderr": {c: float(x) for c, x in zip(bp.combos, beta_se)}}
        ),
        "base_parameters_units": base_units(bp),
        "inertia_projection": {
            "moved": moved,
            "method": "nearest standard parameters in the null space of G with positive-definite pseudo-inertia",
            "base_parameter_change": float(np.max(np.abs(bp.G @ pi_c - beta))),
            "base_parameter_change_se": _in_se(bp.G @ pi_c - beta, beta_se, beta),
        },
        "effects": items,
        "declared_dynamics_replaced": removed,
    }
    path = folder / EFFECTS_FILE
    path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    logger.info("saved the identified model to %s", folder)
    return {"urdf": urdf, "effects": path}


def _in_se(change: np.ndarray, se: np.ndarray | None, beta: np.ndarray) -> float | None:
    """The largest base-parameter change in its standard errors (``None`` without them; held ones left out)."""
    if se is None:
        return None
    free = _free(se, beta)
    return float(np.max(np.abs(change[free]) / np.asarray(se)[free])) if free.size else 0.0


def _number(path: Path, field_: str, value: object) -> float:
    return require_number(f"{path}: field '{field_}'", value, bound="any", error=DataError)


def load_saved_model(folder: str | Path) -> SavedModel:
    """Read a saved model folder.

    Raises:
        DataError: a file is missing or malformed, or an effect is unknown (the message
            names the file and the field).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DataError(
            f"{folder}: not a folder; expected a saved model with {MODEL_FILE} and {EFFECTS_FILE}"
        )
    for name in (MODEL_FILE, EFFECTS_FILE):
        if not (folder / name).is_file():
            raise DataError(
                f"{folder}: missing {name}; expected a saved model with {MODEL_FILE} and {EFFECTS_FILE}"
            )
    path = folder / EFFECTS_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(f"{path}: not readable JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise DataError(f"{path}: field 'format' must be {FORMAT!r}")
    ts = _number(path, "ts", doc.get("ts"))
    if ts <= 0:
        raise DataError(f"{path}: field 'ts' must be > 0 s, got {ts!r}")
    zero = doc.get("pendulum_zero", "auto")
    if zero not in ("auto", "upright", "hanging"):
        raise DataError(f"{path}: field 'pendulum_zero' must be 'upright' or 'hanging', got {zero!r}")
    model = FurutaModel.from_urdf(folder / MODEL_FILE, pendulum_zero=zero)
    g = doc.get("gravity")
    if g is not None:
        if not (isinstance(g, list) and len(g) == 3):
            raise DataError(f"{path}: field 'gravity' must be three numbers [m/s^2]")
        grav = [_number(path, "gravity", x) for x in g]
        model.pin_model.gravity = pin.Motion(np.array(grav), np.zeros(3))
        model.data = model.pin_model.createData()
    reg = registry()
    raw = doc.get("effects")
    if not isinstance(raw, list):
        raise DataError(f"{path}: field 'effects' must be a list")
    effects = []
    for i, e in enumerate(raw):
        where = f"effects[{i}]"
        if not isinstance(e, dict) or not isinstance(e.get("name"), str):
            raise DataError(f"{path}: field '{where}.name' must be an effect name")
        name = e["name"]
        if name == "candidate":
            if not isinstance(e.get("expression"), str):
                raise DataError(f"{path}: field '{where}.expression' must be the candidate's expression")
            effect: Effect = CandidateEffect(e["expression"])
        elif name in reg:
            effect = reg[name]
        else:
            raise DataError(
                f"{path}: field '{where}.name': unknown effect {name!r}; known: {', '.join(reg)}, candidate"
            )
        params = e.get("params")
        coeffs = e.get("coefficients")
        settings = e.get("settings", {})
        if not isinstance(params, dict) or not isinstance(coeffs, list) or not isinstance(settings, dict):
            raise DataError(
                f"{path}: field '{where}' needs 'params' and 'settings' objects and a 'coefficients' list"
            )
        p = {k: _number(path, f"{where}.params.{k}", v) for k, v in params.items()}
        c = np.array([_number(path, f"{where}.coefficients", v) for v in coeffs])
        s = {k: _number(path, f"{where}.settings.{k}", v) for k, v in settings.items()}
        effects.append(SavedEffect(effect, p, c, s))
    meta = {k: v for k, v in doc.items() if k != "effects"}
    counts = _rig_counts(path, doc.get("rig"))
    if counts is not None:
        model.counts_per_rev = counts  # type: ignore[attr-defined]  # read by model.declared
    return SavedModel(folder, model, tuple(effects), ts, meta, counts, _base_stderr(path, doc))


def _base_stderr(path: Path, doc: dict[str, object]) -> dict[str, float] | None:
    """The ``base_parameters_stderr`` object, checked against ``base_parameters`` (``None`` when absent).

    Files written before identify saved it have none; the Monte Carlo then holds the inertias.
    """
    raw_se = doc.get("base_parameters_stderr")
    if raw_se is None:
        return None
    raw_beta = doc.get("base_parameters")
    if not isinstance(raw_se, dict) or not isinstance(raw_beta, dict) or sorted(raw_se) != sorted(raw_beta):
        raise DataError(
            f"{path}: field 'base_parameters_stderr' must have the keys of 'base_parameters', "
            "as an object {combination: standard error >= 0}"
        )
    out = {}
    for combo, v in raw_se.items():
        where = f"base_parameters_stderr.{combo}"
        se = require_number(f"{path}: field '{where}'", v, bound="non_negative", error=DataError)
        out[str(combo)] = se
    for combo, v in raw_beta.items():
        _number(path, f"base_parameters.{combo}", v)
    return out


def _rig_counts(path: Path, rig: object) -> tuple[int, int] | None:
    """The encoders of the ``rig`` section (absent in files written before it existed: none declared)."""
    if rig is None:
        return None
    if not isinstance(rig, dict):
        raise DataError(
            f"{path}: field 'rig' must be an object with torque_limit, counts_per_rev, control_ts"
        )
    counts = rig.get("counts_per_rev")
    if counts is None:
        return None
    if not (
        isinstance(counts, list) and len(counts) == 2 and all(isinstance(c, int) and c > 0 for c in counts)
    ):
        raise DataError(f"{path}: field 'rig.counts_per_rev' must be two whole numbers > 0 (arm, pendulum)")
    return int(counts[0]), int(counts[1])
