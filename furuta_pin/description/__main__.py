"""``python -m furuta_pin.description``: print a rig's URDF, or regenerate the preset URDFs.

Bad input (an unknown rig, a folder that is missing or not writable, conflicting
options) prints one ``error: ...`` line on stderr and exits with status 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

from furuta_pin.cli import Parser, UsageError, exit_status, given_flags, guard_paths, refuse_conflicts
from furuta_pin.description.rig import PRESETS
from furuta_pin.description.urdf import write_urdf
from furuta_pin.errors import FurutaError

__all__ = ["main"]


def _parser() -> Parser:
    parser = Parser(
        prog="python -m furuta_pin.description",
        description="Write the URDF of a rig, or regenerate the preset URDFs.",
    )
    parser.add_argument("--rig", default=None, help="preset name to print as URDF")
    parser.add_argument(
        "--write-presets",
        metavar="DIR",
        nargs="?",
        const="urdf",
        default=None,
        help="write every preset URDF into DIR (default: ./urdf), an existing writable folder",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m furuta_pin.description [--rig NAME | --write-presets [DIR]]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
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
            guard_paths(output_dirs={"--write-presets": (out, names)})
            for name in names:
                guard_paths(outputs={"--write-presets": out / name})
            for name, rig in PRESETS.items():
                (out / f"{name}.urdf").write_text(write_urdf(rig), encoding="utf-8")
                print(out / f"{name}.urdf")
            return 0
        name = "hernandez_guzman" if args.rig is None else args.rig
        if name not in PRESETS:
            raise UsageError(f"--rig: unknown rig {name!r}; valid names: {', '.join(sorted(PRESETS))}")
    except (SystemExit, FurutaError, OSError) as exc:
        return exit_status(exc, "--write-presets")
    print(write_urdf(PRESETS[name]), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
