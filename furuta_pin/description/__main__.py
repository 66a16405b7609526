"""``python -m furuta_pin.description``: print a rig's URDF, or regenerate the preset URDFs.

``--rig`` takes a preset name (its URDF is written from the rig's fields) or a URDF file, as
``python -m furuta_pin.sim --rig`` does: the file is read, checked by the one loader
(:func:`~furuta_pin.description.urdf.load_description`, under ``--gravity`` for a file whose up is
not +z) and printed as written; it is never modified.

Bad input (an unknown rig, an invalid URDF, a folder that is missing or not writable, conflicting
options) prints one ``error: ...`` line on stderr and exits with status 2.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from furuta_pin.cli import (
    Parser,
    UsageError,
    add_overwrite,
    attach_values,
    exit_status,
    given_flags,
    gravity_vector,
    guard_paths,
    refuse_conflicts,
)
from furuta_pin.description.rig import PRESETS
from furuta_pin.description.urdf import load_description, write_urdf
from furuta_pin.errors import FurutaError

__all__ = ["main"]


def _parser() -> Parser:
    parser = Parser(
        prog="python -m furuta_pin.description",
        description="Write the URDF of a rig, or regenerate the preset URDFs.",
    )
    parser.add_argument(
        "--rig", default=None, help="preset name or URDF file to print (default hernandez_guzman)"
    )
    parser.add_argument(
        "--gravity",
        default=None,
        help="GX,GY,GZ [m/s^2]: the gravity of a URDF file whose up is not +z (default 0,0,-9.81)",
    )
    parser.add_argument(
        "--write-presets",
        metavar="DIR",
        nargs="?",
        const="urdf",
        default=None,
        help="write every preset URDF into DIR (default: ./urdf), an existing writable folder",
    )
    add_overwrite(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m furuta_pin.description [--rig NAME | --write-presets [DIR]]``."""
    argv = attach_values(list(sys.argv[1:] if argv is None else argv), ["--gravity"])  # -9.81 is a value
    try:
        args = _parser().parse_args(argv)
        refuse_conflicts(
            given_flags(argv),
            [("--rig", "--write-presets")],
            {("--rig", "--write-presets"): "one prints, one writes"},
        )
        if args.write_presets is not None:
            out = Path(args.write_presets)
            if not out.is_dir():
                raise UsageError(f"--write-presets: {out} is not an existing directory")
            names = [f"{name}.urdf" for name in PRESETS]
            guard_paths(output_dirs={"--write-presets": (out, names)}, overwrite=args.overwrite)
            for name in names:
                guard_paths(outputs={"--write-presets": out / name}, overwrite=args.overwrite)
            for name, rig in PRESETS.items():
                (out / f"{name}.urdf").write_text(write_urdf(rig), encoding="utf-8")
                print(out / f"{name}.urdf")
            return 0
        name = "hernandez_guzman" if args.rig is None else args.rig
        if name in PRESETS:
            if args.gravity is not None:
                raise UsageError(
                    "--gravity applies to a URDF file given by --rig; a preset's gravity is its field 'g'"
                )
            text = write_urdf(PRESETS[name])
        elif os.path.lexists(name):
            text = _checked_file(name, args.gravity)
        else:
            raise UsageError(
                f"--rig: unknown rig {name!r}; expected a URDF file or one of {', '.join(sorted(PRESETS))}"
            )
    except (SystemExit, FurutaError, OSError) as exc:
        return exit_status(exc, "--write-presets")
    print(text, end="" if text.endswith("\n") else "\n")
    return 0


def _checked_file(path: str, gravity: str | None) -> str:
    """The text of the URDF file ``path``, once the loader has checked it (under ``gravity``, GX,GY,GZ)."""
    guard_paths(inputs=[path])  # a regular file of bounded size, before it is opened
    g = gravity_vector(gravity) if gravity is not None else None
    description = load_description(path, gravity=g)
    return description.xml


if __name__ == "__main__":
    raise SystemExit(main())
