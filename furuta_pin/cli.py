"""The one command-line base: parser, usage error, value parsers, path guards and the ``error:`` exit.

Every ``python -m furuta_pin.*`` command builds its parser with :class:`Parser`
and parses values with the helpers here, so that bad input always gives one
``error: ...`` line on stderr and exit status 2, without a traceback.

Before any work a command calls :func:`guard_paths` with every file it reads and
every file or folder it writes (docs/reliability.md): inputs must be regular files
within ``--max-bytes``, outputs must be writable and none of the inputs (same path,
symlink or hard link); :func:`refuse_conflicts` rejects options that contradict
each other, naming both.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

from furuta_pin.errors import FurutaError
from furuta_pin.files import DEFAULT_MAX_BYTES, check_input, check_output_dir, check_output_file
from furuta_pin.validate import Bound, require_number

__all__ = [
    "EXIT_OK",
    "EXIT_RUN",
    "EXIT_USAGE",
    "Parser",
    "UsageError",
    "add_max_bytes",
    "attach_values",
    "exit_status",
    "floats",
    "given_flags",
    "guard_paths",
    "number",
    "refuse_conflicts",
    "writable_folder",
]

PathLike = str | os.PathLike[str]

EXIT_OK = 0
EXIT_RUN = 1  # the work itself failed (a diverged simulation)
EXIT_USAGE = 2  # bad input: one ``error: ...`` line on stderr


class UsageError(FurutaError, ValueError):
    """A command-line value could not be parsed or is out of range (exit status 2)."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are raised as :class:`UsageError`, not printed."""

    def error(self, message: str) -> None:  # type: ignore[override]  # argparse declares NoReturn
        """Raise instead of printing the usage and exiting."""
        raise UsageError(message)


def attach_values(argv: Sequence[str], valued: Sequence[str]) -> list[str]:
    """Join ``--opt -1,2`` into ``--opt=-1,2`` for the options in ``valued``.

    Argparse otherwise reads a value that starts with a minus sign and a digit as
    an option.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if (
            tok in valued
            and nxt is not None
            and len(nxt) > 1
            and nxt[0] == "-"
            and (nxt[1].isdigit() or nxt[1] == ".")
        ):
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def floats(text: str, option: str) -> list[float]:
    """Parse comma-separated finite numbers; :class:`UsageError` names ``option``."""
    try:
        values = [float(t) for t in text.replace(" ", "").split(",") if t != ""]
    except ValueError:
        raise UsageError(f"{option} must be comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise UsageError(f"{option} must be comma-separated finite numbers, got {text!r}")
    return values


_BOUND_TEXT = {
    "positive": "a finite number > 0",
    "non_negative": "a finite number >= 0",
    "any": "a finite number",
}


def number(bound: Bound = "positive") -> Callable[[str], float]:
    """An argparse ``type`` reading one finite number within ``bound`` (through ``require_number``)."""

    def parse(text: str) -> float:
        try:
            return require_number("value", float(text), bound=bound, error=UsageError)
        except (ValueError, UsageError):
            raise argparse.ArgumentTypeError(f"expected {_BOUND_TEXT[bound]}, got {text!r}") from None

    parse.__name__ = f"{bound} number"
    return parse


def add_max_bytes(parser: argparse.ArgumentParser) -> None:
    """Add ``--max-bytes N``, the size cap of every input file of the command."""
    parser.add_argument(
        "--max-bytes",
        type=int,
        default=DEFAULT_MAX_BYTES,
        metavar="N",
        help=f"largest input file accepted [bytes] (default {DEFAULT_MAX_BYTES})",
    )


def given_flags(argv: Sequence[str]) -> set[str]:
    """The ``--flags`` written on a command line (``--opt=value`` counted as ``--opt``)."""
    return {a.split("=", 1)[0] for a in argv if a.startswith("--")}


def refuse_conflicts(
    given: set[str], pairs: Iterable[tuple[str, str]], why: Mapping[tuple[str, str], str] | None = None
) -> None:
    """Raise :class:`UsageError` naming the first pair of ``pairs`` whose two flags are both given."""
    for a, b in pairs:
        if a in given and b in given:
            reason = (why or {}).get((a, b))
            raise UsageError(f"{a} conflicts with {b}" + (f": {reason}" if reason else ""))


def guard_paths(
    *,
    inputs: Iterable[PathLike | None] = (),
    outputs: Mapping[str, PathLike | None] | None = None,
    output_dirs: Mapping[str, tuple[PathLike | None, Sequence[str]]] | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
    create_parents: bool = False,
) -> None:
    """Check every input and output of a command before any work (:mod:`furuta_pin.files`).

    Args:
        inputs: the files the command reads (None entries are skipped).
        outputs: flag -> the file it writes (None skipped).
        output_dirs: flag -> (folder, the names written inside it) (None skipped).
        max_bytes: the size cap of an input [bytes], raised with ``--max-bytes``.
        create_parents: the writers create missing parent folders of ``outputs``.

    Raises:
        UsageError: a non-positive ``max_bytes``.
        PathError: an input that is no regular file or too large; an output that is an
            input, a folder, or not writable.
    """
    if not (isinstance(max_bytes, int) and max_bytes > 0):
        raise UsageError(f"--max-bytes must be a whole number of bytes > 0, got {max_bytes!r}")
    ins = [p for p in inputs if p is not None]
    for src in ins:
        check_input(src, max_bytes=max_bytes, lift="--max-bytes")
    for label, out in (outputs or {}).items():
        if out is not None:
            check_output_file(out, ins, label=label, create_parent=create_parents)
    for label, (folder, names) in (output_dirs or {}).items():
        if folder is not None:
            check_output_dir(folder, names, ins, label=label)


def exit_status(exc: BaseException, label: str = "output") -> int:
    """Print the one ``error:`` line of a command that failed on bad input; returns its exit status.

    ``SystemExit`` (``--help``) passes its status through; a package error prints its
    message; an ``OSError`` (an output that could not be written after all) names the
    file, or ``label``.
    """
    if isinstance(exc, SystemExit):
        return int(exc.code or 0)
    if isinstance(exc, OSError) and not isinstance(exc, FurutaError):
        message = f"{label} {exc.filename or ''}: cannot write ({exc.strerror or exc})"
    else:
        message = str(exc)
    print(f"error: {message}", file=sys.stderr)
    return EXIT_USAGE


def writable_folder(path: str, option: str = "--out") -> None:
    """Create the output folder ``path`` if needed and check it can be written; :class:`UsageError` names ``option``."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".furuta_write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UsageError(
            f"{option} {str(folder)!r} is not a writable folder ({exc.strerror or exc})"
        ) from None
