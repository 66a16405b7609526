"""The options of a conversion (the CLI's flags as a frozen dataclass)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from furuta_pin.budget import MAX_ROWS
from furuta_pin.errors import DataError
from furuta_pin.files import DEFAULT_MAX_BYTES
from furuta_pin.io.glitches import GlitchConfig
from furuta_pin.io.voltage import MotorForm

__all__ = ["ConvertOptions"]


@dataclass(frozen=True)
class ConvertOptions:
    """How to convert a log.

    Attributes:
        rig: preset rig name for the motor constants and the voltage limit (None: CLI constants only).
        group: the TDMS group (trajectory) to read.
        dt: the uniform grid step [s] (None: the 1-2-5 value above the mean source interval).
        ts: the sample period of a source without time stamps (TDMS) [s].
        km: torque constant override [N m/A].
        rm: armature resistance override [Ohm].
        kb: back-emf constant override [V s/rad].
        motor_form: ``"stall"`` (``km V / R``) or ``"static"`` (``km (V - kb w) / R``).
        drop_glitches: drop glitch rows (and report them) instead of refusing.
        glitch: thresholds of the glitch tests.
        fix_signs: flip an encoder whose direction the sign tests find reversed.
        flip_arm: flip the arm angle regardless of the test.
        flip_pend: flip the pendulum angle regardless of the test.
        zero_input: the source has no command: log ``tau = 0`` (free swings).
        current_scale: factor from the source's current unit to A (NTNU: 1e-3, mA).
        command_kind: what the PlotJuggler command column holds, ``"voltage"`` or ``"torque"``.
        command_column: the PlotJuggler command column.
        max_bytes: the size cap of the source file [bytes].
        max_rows: the most rows the canonical log may have after resampling [-].
        lift_bytes: how the caller raises ``max_bytes`` (named in the message).
        lift_rows: how the caller raises ``max_rows`` (named in the message).
    """

    rig: str | None = None
    group: str | None = None
    dt: float | None = None  # [s]
    ts: float | None = None  # [s]
    km: float | None = None  # [N m/A]
    rm: float | None = None  # [Ohm]
    kb: float | None = None  # [V s/rad]
    motor_form: MotorForm = "stall"
    drop_glitches: bool = False
    glitch: GlitchConfig = GlitchConfig()
    fix_signs: bool = True
    flip_arm: bool = False
    flip_pend: bool = False
    zero_input: bool = False
    current_scale: float | None = None  # [A per source unit]
    command_kind: str = "voltage"
    command_column: str = "/effort_control/data.0"
    max_bytes: int = DEFAULT_MAX_BYTES  # [bytes]
    max_rows: int = MAX_ROWS  # [-]
    lift_bytes: str = "max_bytes"
    lift_rows: str = "max_rows"

    def __post_init__(self) -> None:
        for name in ("dt", "ts", "km", "rm", "current_scale"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise DataError(f"--{name.replace('_', '-')} must be a positive number, got {value!r}")
        if self.kb is not None and not (math.isfinite(self.kb) and self.kb >= 0):
            raise DataError(f"--kb must be a number >= 0, got {self.kb!r}")
        if self.motor_form not in ("stall", "static"):
            raise DataError(f"--motor-form must be 'stall' or 'static', got {self.motor_form!r}")
        if self.command_kind not in ("voltage", "torque"):
            raise DataError(f"--command-kind must be 'voltage' or 'torque', got {self.command_kind!r}")
