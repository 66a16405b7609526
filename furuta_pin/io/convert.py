"""One conversion: read a source format, clean it, and return the canonical log.

Steps, each recorded as a note (and logged at INFO):

1. read the format (:data:`FORMATS`) in its own units;
2. degrees to radians;
3. glitches (:mod:`.glitches`): drop them with ``drop_glitches`` (rows reported) or refuse;
4. irregular time onto a uniform grid (:mod:`.resample`); time shifted to start at 0;
5. the pendulum's zero to upright (:mod:`.zero`);
6. the encoders' directions against the command and each other (:mod:`.signs`);
7. voltage to torque by the rig's static motor model (:mod:`.voltage`), voltage kept.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from furuta_pin.description.rig import get_rig
from furuta_pin.errors import DataError, RigError
from furuta_pin.files import check_input
from furuta_pin.io.canonical import Converted
from furuta_pin.io.glitches import GlitchConfig, check_or_drop, find_glitches
from furuta_pin.io.ntnu import read_ntnu
from furuta_pin.io.options import ConvertOptions
from furuta_pin.io.plotjuggler import read_plotjuggler
from furuta_pin.io.raw import RawLog
from furuta_pin.io.resample import is_uniform, resample
from furuta_pin.io.signs import arm_sign, pendulum_sign
from furuta_pin.io.tdms import read_tdms
from furuta_pin.io.voltage import StaticMotor
from furuta_pin.io.zero import detect_zero, smoothed_derivatives, to_upright

__all__ = ["FORMATS", "convert"]

logger = logging.getLogger(__name__)

Reader = Callable[[Path, ConvertOptions], RawLog]
FORMATS: dict[str, Reader] = {
    "qube_tdms": read_tdms,
    "ntnu_csv": read_ntnu,
    "plotjuggler_ros2": read_plotjuggler,
}
_ANGLES = ("theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend")


def _motor(options: ConvertOptions) -> StaticMotor | None:
    if options.rig is not None:
        try:
            rig = get_rig(options.rig)
        except RigError as exc:
            raise DataError(str(exc)) from None
        return StaticMotor.from_rig(rig, options.km, options.rm, options.kb)
    if options.km is not None and options.rm is not None:
        return StaticMotor(
            km=options.km, r=options.rm, kb=options.kb if options.kb is not None else options.km
        )
    return None


def _glitch_config(options: ConvertOptions) -> GlitchConfig:
    cfg = options.glitch
    if options.rig is not None and math.isinf(cfg.max_voltage):
        limit = get_rig(options.rig).voltage_limit
        if math.isfinite(limit):
            cfg = GlitchConfig(cfg.max_rate, cfg.margin, cfg.half_window, 1.5 * limit, cfg.max_current)
    return cfg


def _current_check(current: np.ndarray, voltage: np.ndarray, omega: np.ndarray, motor: StaticMotor) -> str:
    model = np.abs(voltage - motor.kb * omega) / motor.r
    on = model > 0.2 * max(float(np.max(model)), 1e-12)
    if on.sum() < 10:
        return "current not checked against the motor model (too few powered samples)"
    ratio = float(np.median(np.abs(current[on])) / np.median(model[on]))
    return (
        f"current check: median |I| logged / |V - kb w| / R = {ratio:.3g} on powered samples "
        f"({'consistent' if 0.5 < ratio < 2 else 'NOT consistent: the unit or the sensor scale is doubtful'})"
    )


def _directions(
    arm: np.ndarray,
    pend: np.ndarray,
    command: np.ndarray | None,
    ts: float,
    options: ConvertOptions,
    notes: list[str],
) -> tuple[float, float]:
    """The arm's and the pendulum's direction factors (+1 keep, -1 flip), each decision noted."""
    a_check = arm_sign(arm, command, ts) if command is not None else None
    sa = -1.0 if options.flip_arm or (options.fix_signs and a_check is not None and a_check.sign < 0) else 1.0
    p_check = pendulum_sign(sa * arm, pend, ts)
    sp = -1.0 if options.flip_pend or (options.fix_signs and p_check.sign < 0) else 1.0
    for label, check, forced, s in (
        ("arm against the command", a_check, options.flip_arm, sa),
        ("pendulum against the arm", p_check, options.flip_pend, sp),
    ):
        if check is None:
            text = "no command, not tested"
        else:
            verdict = (
                "reversed" if check.sign < 0 else ("as the package's" if check.conclusive else "inconclusive")
            )
            text = f"t = {check.tstat:+.1f} (n_eff), {verdict}"
        action = "flipped (forced by option)" if forced else ("flipped" if s < 0 else "kept")
        notes.append(f"direction {label}: {text}; {action}")
    return sa, sp


def convert(src: str | Path, fmt: str, options: ConvertOptions | None = None) -> Converted:
    """Convert ``src`` of format ``fmt`` to the canonical log (the file is only read).

    Raises:
        DataError: unknown format, missing file, missing channel, glitches without
            ``drop_glitches``, voltage without motor constants; one line naming the file.
    """
    options = options or ConvertOptions()
    path = Path(src)
    if fmt not in FORMATS:
        raise DataError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    check_input(path, max_bytes=options.max_bytes, lift=options.lift_bytes)
    motor = _motor(options)
    raw = FORMATS[fmt](path, options)
    notes = list(raw.notes)
    ch = dict(raw.channels)
    vals = dict(ch)
    hanging = raw.hanging_reading
    if raw.angle_unit == "deg":
        for name in _ANGLES:
            if name in ch:
                ch[name] = np.radians(ch[name])
        hanging = math.radians(hanging)
        notes.append("degrees converted to radians")
    keep, note = check_or_drop(
        find_glitches(raw.t, ch, _glitch_config(options)), raw.rows, vals, options.drop_glitches, str(path)
    )
    if note:
        notes.append(note)
        logger.info("%s: %s", path, note)
        t, ch = raw.t[keep], {k: v[keep] for k, v in ch.items()}
    else:
        t = raw.t
    t0 = float(t[0])
    t = t - t0  # before resampling: an epoch time (1.7e9 s) would round the grid's steps
    if t0 != 0.0:
        notes.append(f"time shifted by {-t0:.9g} s to start at 0")
    if options.dt is not None or not is_uniform(t):
        try:
            t, ch, info = resample(t, ch, options.dt, max_rows=options.max_rows, lift=options.lift_rows)
        except DataError as exc:
            raise DataError(f"{path}: {exc}") from None
        notes.append(info.note())
    ts = float(np.median(np.diff(t)))
    zero = detect_zero(ch["theta_pend"], ts, hanging, ch["theta_arm"])
    notes.append(zero.note())
    pend = to_upright(ch["theta_pend"], zero)
    sa, sp = _directions(ch["theta_arm"], pend, ch.get("voltage", ch.get("tau")), ts, options, notes)
    cols: dict[str, np.ndarray] = {
        "t": t,
        "theta_arm": sa * ch["theta_arm"],
        "theta_pend": to_upright(ch["theta_pend"], zero, sp),
    }
    if "dtheta_arm" in ch:
        cols["dtheta_arm"] = sa * ch["dtheta_arm"]
    if "dtheta_pend" in ch:
        cols["dtheta_pend"] = sp * ch["dtheta_pend"]
    omega = cols.get("dtheta_arm")
    if omega is None:
        omega = smoothed_derivatives(cols["theta_arm"], ts)[1]
    if "voltage" in ch:
        if motor is None:
            raise DataError(
                f"{path}: the log holds voltage; expected --rig NAME with motor constants, or --km and --rm"
            )
        cols["voltage"] = ch["voltage"]
        cols["tau"] = motor.torque(cols["voltage"], omega, options.motor_form)
        notes.append(motor.note(options.motor_form))
        limit = get_rig(options.rig).voltage_limit if options.rig is not None else math.inf
        over = np.abs(cols["voltage"]) > limit
        if over.any():
            notes.append(
                f"{int(over.sum())} samples command |V| above the rig's {limit:g} V limit (max "
                f"{float(np.max(np.abs(cols['voltage']))):.3g} V); tau is computed from the logged voltage, not clipped"
            )
        if "current" in ch:
            notes.append(_current_check(ch["current"], cols["voltage"], omega, motor))
    elif "tau" in ch:
        cols["tau"] = ch["tau"]
    elif options.zero_input:
        cols["tau"] = np.zeros_like(t)
    else:
        raise DataError(f"{path}: no command channel; expected voltage or torque (or --zero-input)")
    if "current" in ch:
        cols["current"] = ch["current"]
    for note in notes:
        logger.info("%s: %s", path, note)
    return Converted(columns=cols, notes=tuple(notes), source=str(path), fmt=fmt)
