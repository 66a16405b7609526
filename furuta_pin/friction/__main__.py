"""Command line: ``python -m furuta_pin.friction identify LOG.csv --step N ...``, ``simulate``, ``recover``.

``identify`` runs one step of the LuGre identification (Acosta section 2.3,
Appendix B) on a user's arm-only log, a CSV with the columns ``t`` [s],
``theta_arm`` [rad] and ``tau`` [N m] (lines starting with ``#`` are comments).
``simulate`` writes such a log from the simulated experiments, as an example.
``recover`` runs all four steps on simulated experiments of an arm with known LuGre
parameters and prints the recovered-versus-true table of docs/friction.md.
Bad input prints one ``error: ...`` line and exits with status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from furuta_pin.budget import MAX_STEPS, require_within
from furuta_pin.cli import Parser, UsageError, exit_status, guard_paths
from furuta_pin.errors import DataError, FurutaError
from furuta_pin.files import DEFAULT_MAX_BYTES
from furuta_pin.friction import experiments as ex
from furuta_pin.friction import identify as idf
from furuta_pin.friction.recovery import PLATEAU_SPEEDS, recover
from furuta_pin.plant.friction import LuGreParams, acosta_table2_lugre
from furuta_pin.table import read_table, write_table
from furuta_pin.validate import Bound, require_number

COLUMNS = ("t", "theta_arm", "tau")
MIN_ROWS = 10
MAX_MAGNITUDE = 1e100  # [SI] beyond this a value is no measurement: its square overflows a fit
DEFAULT_INERTIA = 0.0065  # [kg m^2] the simulated arm's J_a (Acosta Table 2)


def read_log(
    path: Path, *, max_bytes: int = DEFAULT_MAX_BYTES, lift: str = "max_bytes"
) -> dict[str, np.ndarray]:
    """Read an arm-only log with :func:`furuta_pin.table.read_table`.

    Raises:
        DataError: naming the file, the column and the row: unreadable, a missing column, a
            malformed or non-finite cell, fewer than :data:`MIN_ROWS` rows, times that do
            not strictly increase, or a magnitude above :data:`MAX_MAGNITUDE`.
    """
    table = read_table(
        path,
        max_bytes=max_bytes,
        lift=lift,
        required=COLUMNS,
        numeric=COLUMNS,
        expected=f"an arm-only log with the columns {', '.join(COLUMNS)}",
    )
    out = {c: table.numbers[c] for c in COLUMNS}
    if out["t"].size < MIN_ROWS:
        raise DataError(f"{path}: {out['t'].size} rows; a step needs at least {MIN_ROWS}")
    back = np.flatnonzero(np.diff(out["t"]) <= 0)
    if back.size:
        k = int(back[0]) + 2
        raise DataError(
            f"{path}: column 't' row {k}: time does not increase ({out['t'][k - 1]:g} s after "
            f"{out['t'][k - 2]:g} s); expected strictly increasing times"
        )
    for c, a in out.items():
        big = np.flatnonzero(np.abs(a) > MAX_MAGNITUDE)
        if big.size:
            raise DataError(
                f"{path}: column '{c}' row {big[0] + 1}: {a[big[0]]:g} is beyond {MAX_MAGNITUDE:g}; "
                "expected a measured value in SI units"
            )
    return out


def write_log(path: Path, columns: dict[str, np.ndarray], meta: dict[str, str]) -> None:
    """Write an arm-only log with ``# key=value`` metadata lines (:func:`furuta_pin.table.write_table`)."""
    write_table(path, {c: columns[c] for c in COLUMNS}, default_format=".9g", comments=meta.items())


def _identify(args: argparse.Namespace) -> int:
    log = read_log(Path(args.log), max_bytes=args.max_bytes, lift="--max-bytes")
    x, u, t = log["theta_arm"], log["tau"], log["t"]
    if args.step == 1:
        r = idf.coulomb_viscous_fit(
            x, u, t, direction=args.direction, v_min=args.v_min, tau_filter=args.tau_filter
        )
        print(f"J_a = {r.inertia:.6g} kg m^2\nsigma2 = {r.sigma2:.6g} N m s/rad\ntau_c = {r.tau_c:.6g} N m")
    elif args.step == 2:
        tp, tn = idf.breakaway_torque(u, t, args.t_start)
        print(f"tau_s+ = {tp:.6g} N m\ntau_s- = {tn:.6g} N m")
    elif args.step == 3:
        if args.dwell is not None:
            _require({"--tau-c": args.tau_c, "--tau-s": args.tau_s})
            pl = idf.speed_plateaus(x, u, t, args.dwell, args.settle)
            vs = idf.stribeck_velocity_plateaus(
                args.tau_c, args.tau_s, args.sigma2, pl, direction=args.direction
            )
        else:
            _require({"--tau-c": args.tau_c, "--tau-s": args.tau_s, "--inertia": args.inertia})
            vs = idf.stribeck_velocity(
                args.tau_c, args.tau_s, args.inertia, x, u, t, direction=args.direction,
                tau_filter=args.tau_filter, sigma2=args.sigma2, v_max=args.v_max,
            )  # fmt: skip
        print(f"v_s = {vs:.6g} rad/s")
    else:
        _step4(args, x, u)
    return 0


def _step4(args: argparse.Namespace, x: np.ndarray, u: np.ndarray) -> None:
    _require({"--tau-s": args.tau_s, "--inertia": args.inertia})
    s0 = idf.presliding_stiffness(x, u, args.tau_s)
    print(f"sigma0 = {s0:.6g} N m/rad")
    if args.step_log is not None:
        _require({"--step-torque": args.step_torque, "--tau-c": args.tau_c, "--v-s": args.v_s})
        step = read_log(Path(args.step_log), max_bytes=args.max_bytes, lift="--max-bytes")
        partial = LuGreParams(s0, 0.0, args.sigma2, args.tau_c, args.tau_s, args.v_s)
        s1, zeta = idf.fit_sigma1(step["theta_arm"], step["t"], args.step_torque, args.inertia, partial)
        print(f"sigma1 = {s1:.6g} N m s/rad (zeta = {zeta:.4g})")
    elif args.zeta is not None:
        s1 = idf.sigma1_from_zeta(s0, args.inertia, args.sigma2, args.zeta)
        print(f"sigma1 = {s1:.6g} N m s/rad (2.38 with zeta = {args.zeta:g})")


def _require(options: dict[str, float | None]) -> None:
    missing = [k for k, v in options.items() if v is None]
    if missing:
        raise DataError(f"this step needs {', '.join(missing)} (from the earlier steps)")


def _simulate(args: argparse.Namespace) -> int:
    fr: LuGreParams = acosta_table2_lugre()
    plant = ex.ArmPlant(DEFAULT_INERTIA if args.inertia is None else args.inertia, fr, ppr=args.ppr)
    require_within(
        f"integration steps ({args.duration:g} s / {plant.h:g} s)",
        math.ceil(args.duration / plant.h),
        args.max_steps,
        "--max-steps",
    )
    ts = fr.tau_s[0]  # type: ignore[index]
    if args.experiment == "square":
        log = ex.square_wave_experiment(plant, 4.0, 1.0, args.duration)
    elif args.experiment == "limit_cycle":
        log = ex.limit_cycle_experiment(plant, 5.0, 20.0, 0.1, args.duration)
    elif args.experiment == "sine":
        log = ex.sine_experiment(plant, 1.1 * ts, 0.1, args.duration)
    elif args.experiment == "plateaus":
        speeds = np.array(PLATEAU_SPEEDS) * 0.93
        log = ex.speed_plateau_experiment(plant, speeds, args.duration / len(speeds))
    elif args.experiment == "step":
        log = ex.step_response_experiment(plant, 0.3 * ts, args.duration)
    else:
        log = ex.ramp_experiment(plant, 0.8 * ts, args.duration)
    write_log(Path(args.out), log.to_columns(), {"experiment": args.experiment, "ppr": str(args.ppr)})
    print(f"wrote {args.out} ({log.t.size} rows)")
    return 0


def _recover(args: argparse.Namespace) -> int:
    print(recover(ppr=args.ppr).markdown())
    return 0


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m furuta_pin.friction", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    a = sub.add_parser("identify", help="one step of the LuGre identification on a CSV log")
    a.add_argument("log", help="CSV with columns t, theta_arm, tau")
    a.add_argument("--step", type=int, choices=(1, 2, 3, 4), required=True)
    a.add_argument("--direction", type=int, choices=(1, -1), default=1, help="+1: (+) column, -1: (-)")
    a.add_argument("--v-min", type=float, default=1.0, help="step 1 speed threshold [rad/s]")
    a.add_argument("--tau-filter", type=float, default=0.01, help="low-pass time constant [s]")
    a.add_argument("--t-start", type=float, default=0.0, help="step 2: skip samples before [s]")
    a.add_argument("--inertia", type=float, help="J_a from step 1 [kg m^2]")
    a.add_argument("--tau-c", type=float, help="tau_c from step 1 [N m]")
    a.add_argument("--tau-s", type=float, help="tau_s from step 2 [N m]")
    a.add_argument("--sigma2", type=float, default=0.0, help="sigma2 from step 1 [N m s/rad]")
    a.add_argument("--zeta", type=float, help="step 4: damping ratio of (2.37) for sigma1 by (2.38)")
    a.add_argument("--v-max", type=float, default=math.inf, help="step 3 (sinusoid): speed cap [rad/s]")
    a.add_argument("--dwell", type=float, help="step 3 on speed plateaus of this length [s]")
    a.add_argument("--settle", type=float, default=0.5, help="step 3: skip the start of each plateau [s]")
    a.add_argument("--v-s", type=float, help="v_s from step 3 [rad/s] (step 4 with --step-log)")
    a.add_argument("--step-log", help="step 4: CSV of a presliding torque step, to fit sigma1")
    a.add_argument("--step-torque", type=float, help="step 4: the torque of that step [N m]")
    a.add_argument(
        "--max-bytes", type=int, default=DEFAULT_MAX_BYTES, help="largest log file accepted [bytes]"
    )
    r = sub.add_parser(
        "recover", help="identify a simulated arm with known LuGre parameters; print the table"
    )
    r.add_argument("--ppr", type=int, default=1024, help="encoder counts per revolution")
    s = sub.add_parser("simulate", help="write a simulated arm-only experiment log")
    s.add_argument("experiment", choices=("square", "limit_cycle", "sine", "plateaus", "ramp", "step"))
    s.add_argument("--out", required=True)
    s.add_argument("--duration", type=float, default=4.0)
    s.add_argument("--ppr", type=int, default=1024)
    s.add_argument("--inertia", type=float, default=None, help=f"J_a [kg m^2] (default {DEFAULT_INERTIA:g})")
    s.add_argument("--max-steps", type=int, default=MAX_STEPS, help="largest number of integration steps")
    return p


# The options that only one step reads: given with another step they would be ignored.
_STEP_ONLY = {
    "--dwell": ("dwell", 3),
    "--settle": ("settle", 3),
    "--v-max": ("v_max", 3),
    "--zeta": ("zeta", 4),
    "--step-log": ("step_log", 4),
    "--step-torque": ("step_torque", 4),
    "--v-min": ("v_min", 1),
    "--t-start": ("t_start", 2),
}
_POSITIVE = ("--v-min", "--tau-filter", "--inertia", "--tau-c", "--tau-s", "--dwell", "--v-s", "--zeta")
_NON_NEGATIVE = ("--sigma2", "--settle", "--t-start")


def _check(args: argparse.Namespace, argv: list[str]) -> None:
    """Refuse out-of-range numbers and options the chosen step or experiment would ignore."""
    given = {a.split("=", 1)[0] for a in argv if a.startswith("--")}
    if args.command == "identify":
        for flag, (_, step) in _STEP_ONLY.items():
            if flag in given and args.step != step:
                raise UsageError(f"{flag} conflicts with --step {args.step}: it is read by step {step} only")
        if args.dwell is not None and "--inertia" in given and args.step == 3:
            raise UsageError("--dwell conflicts with --inertia: step 3 on plateaus does not use J_a")
        if args.zeta is not None and args.step_log is not None:
            raise UsageError("--zeta conflicts with --step-log: sigma1 comes from one of them")
        for flag in (*_POSITIVE, *_NON_NEGATIVE):
            value = getattr(args, flag[2:].replace("-", "_"))
            if value is not None:
                bound: Bound = "positive" if flag in _POSITIVE else "non_negative"
                require_number(flag, value, bound=bound, error=UsageError)
        if not (args.v_max > 0):
            raise UsageError(f"--v-max must be a number > 0 (inf for none), got {args.v_max!r}")
        if args.max_bytes <= 0:
            raise UsageError(f"--max-bytes must be a whole number > 0, got {args.max_bytes}")
        inputs = [args.log] + ([args.step_log] if args.step_log is not None else [])
        guard_paths(inputs=inputs, max_bytes=args.max_bytes)
    elif args.command == "simulate":
        require_number("--duration", args.duration, error=UsageError)
        if args.inertia is not None:
            require_number("--inertia", args.inertia, error=UsageError)
        if args.max_steps <= 0:
            raise UsageError(f"--max-steps must be a whole number > 0, got {args.max_steps}")
        guard_paths(outputs={"--out": args.out})
    if getattr(args, "ppr", 1) < 0:
        raise UsageError(f"--ppr must be a whole number of counts >= 0, got {args.ppr}")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = _parser().parse_args(argv)
        _check(args, argv)
        if args.command == "identify":
            return _identify(args)
        return _recover(args) if args.command == "recover" else _simulate(args)
    except (SystemExit, FurutaError, ValueError, OSError) as exc:  # ValueError: the experiments' own checks
        return exit_status(exc, "--out")


if __name__ == "__main__":
    sys.exit(main())
