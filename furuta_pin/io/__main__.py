"""``python -m furuta_pin.io convert SRC --format FORMAT --out LOG.csv [--rig NAME] [--group G] ...``.

Writes the canonical identify CSV (docs/identification_real.md) from a real rig's log,
and prints what the conversion did. Bad input prints one line ``error: ...`` on
stderr and exits with status 2; the input file is never modified.
"""

from __future__ import annotations

import argparse
import logging
import sys

from furuta_pin.budget import MAX_ROWS
from furuta_pin.cli import Parser, UsageError, add_max_bytes, exit_status, given_flags, guard_paths, number
from furuta_pin.errors import FurutaError

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    from furuta_pin.io.convert import FORMATS

    p = Parser(prog="python -m furuta_pin.io", description="Importers of real rigs' logs.")
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("convert", help="convert a log to the canonical identify CSV")
    c.add_argument("src", help="the source log (only read)")
    c.add_argument("--format", required=True, help=f"one of {', '.join(FORMATS)}")
    c.add_argument("--out", required=True, help="the canonical CSV to write")
    c.add_argument("--rig", help="preset rig for the motor constants and voltage limit (e.g. qube_servo2)")
    c.add_argument("--group", help="TDMS group (trajectory) to read")
    c.add_argument(
        "--dt", type=number(), help="uniform grid step [s] (default: the 1-2-5 step above the mean interval)"
    )
    c.add_argument(
        "--ts", type=number(), help="sample period of a source without time stamps [s] (TDMS: 0.008)"
    )
    c.add_argument("--km", type=number(), help="motor torque constant [N m/A] (overrides the rig)")
    c.add_argument("--rm", type=number(), help="armature resistance [Ohm] (overrides the rig)")
    c.add_argument("--kb", type=number("non_negative"), help="back-emf constant [V s/rad] (default km)")
    c.add_argument(
        "--motor-form",
        choices=("stall", "static"),
        default="stall",
        help="tau = km V/R (stall, default) or km (V - kb w)/R",
    )
    c.add_argument(
        "--drop-glitches", action="store_true", help="drop glitch rows (reported) instead of refusing"
    )
    c.add_argument(
        "--max-rate",
        type=number(),
        default=100.0,
        help="fastest physical joint rate for the glitch test [rad/s]",
    )
    c.add_argument("--keep-signs", action="store_true", help="never flip an encoder direction")
    c.add_argument("--flip-arm", action="store_true", help="reverse the arm angle (whatever the test finds)")
    c.add_argument(
        "--flip-pend", action="store_true", help="reverse the pendulum angle (whatever the test finds)"
    )
    c.add_argument("--zero-input", action="store_true", help="the log has no command: write tau = 0")
    c.add_argument("--current-scale", type=number(), help="source current unit in A (NTNU default 1e-3, mA)")
    c.add_argument(
        "--command-kind", choices=("voltage", "torque"), default="voltage", help="PlotJuggler command unit"
    )
    c.add_argument("--command-column", default="/effort_control/data.0", help="PlotJuggler command column")
    c.add_argument("-q", "--quiet", action="store_true", help="print only the output path")
    add_max_bytes(c)
    c.add_argument(
        "--max-rows",
        type=int,
        default=MAX_ROWS,
        metavar="N",
        help=f"most rows of the canonical log after resampling (default {MAX_ROWS})",
    )
    return p


# (flag, flag, why) pairs that contradict each other.
_CONFLICTS = (
    ("--keep-signs", "--flip-arm", "one never flips, the other always flips"),
    ("--keep-signs", "--flip-pend", "one never flips, the other always flips"),
)
# Options that only one format reads.
_FORMAT_ONLY = {
    "--group": "qube_tdms",
    "--ts": "qube_tdms",
    "--command-kind": "plotjuggler_ros2",
    "--command-column": "plotjuggler_ros2",
    "--current-scale": "ntnu_csv",
}


def _check(args: argparse.Namespace, argv: list[str]) -> None:
    """Refuse contradicting options and bad paths before any work or any log line."""
    from furuta_pin.io.convert import FORMATS

    if args.format not in FORMATS:
        raise UsageError(f"unknown format {args.format!r}; expected one of {', '.join(FORMATS)}")
    given = given_flags(argv)
    for a, b, why in _CONFLICTS:
        if a in given and b in given:
            raise UsageError(f"{a} conflicts with {b}: {why}")
    for flag, fmt in _FORMAT_ONLY.items():
        if flag in given and args.format != fmt:
            raise UsageError(f"{flag} conflicts with --format {args.format}: only {fmt} reads it")
    if args.max_rows <= 0:
        raise UsageError(f"--max-rows must be a whole number > 0, got {args.max_rows}")
    guard_paths(inputs=[args.src], outputs={"--out": args.out}, max_bytes=args.max_bytes)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = _parser().parse_args(argv)
        _check(args, argv)
    except (SystemExit, FurutaError) as exc:
        return exit_status(exc)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="INFO %(message)s")
    try:
        from furuta_pin.io.canonical import write_canonical
        from furuta_pin.io.convert import convert
        from furuta_pin.io.glitches import GlitchConfig
        from furuta_pin.io.options import ConvertOptions

        options = ConvertOptions(
            rig=args.rig,
            group=args.group,
            dt=args.dt,
            ts=args.ts,
            km=args.km,
            rm=args.rm,
            kb=args.kb,
            motor_form=args.motor_form,
            drop_glitches=args.drop_glitches,
            glitch=GlitchConfig(max_rate=args.max_rate),
            fix_signs=not args.keep_signs,
            flip_arm=args.flip_arm,
            flip_pend=args.flip_pend,
            zero_input=args.zero_input,
            current_scale=args.current_scale,
            command_kind=args.command_kind,
            command_column=args.command_column,
            max_bytes=args.max_bytes,
            max_rows=args.max_rows,
            lift_bytes="--max-bytes",
            lift_rows="--max-rows",
        )
        conv = convert(args.src, args.format, options)
        path = write_canonical(conv, args.out)
    except (FurutaError, OSError) as exc:
        return exit_status(exc, "--out")
    if not args.quiet:
        print(
            f"{conv.source} ({conv.fmt}) -> {path}: {conv.n} samples, ts = {conv.ts:.6g} s, columns {', '.join(conv.columns)}"
        )
        for note in conv.notes:
            print(f"  note: {note}")
    else:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
