"""The one CSV reader and writer of the package: columns of numbers (and text), with row numbers.

Every log the package reads or writes (the simulator's ``sim.csv``, the canonical
measured log, the arm-only friction log, the importers' CSV sources) goes through
:func:`read_table` and :func:`write_table`.

File form: optional ``# key=value`` comment lines before the header (kept as
:attr:`Table.meta`; ``#`` lines further down are skipped too), a header row of column
names, then one row per sample. Row 1 is the first data row after the header; blank
lines are skipped, and messages give the file's line number as well.

Reading is size-capped and refuses non-regular files (:mod:`furuta_pin.files`). Cells
are split by the C ``csv`` module and each column is converted in one
``numpy.fromiter`` pass; only a column that fails is walked cell by cell, to name the
first bad cell. Every rejection is a :class:`~furuta_pin.errors.DataError` of one line
naming the file, the column and the row: a malformed or over-long cell, an empty cell
(unless ``empty="nan"``), a non-finite number, a row of the wrong width, a missing or
duplicate column, bytes that are not UTF-8.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.files import DEFAULT_MAX_BYTES, read_text

__all__ = ["MAX_NUMBER_CHARS", "Table", "parse_table", "read_table", "write_table"]

MAX_NUMBER_CHARS = 64  # [characters] the longest cell read as a number
_CSV_FIELD_LIMIT = 131072  # [characters] the csv module's default field size limit


@dataclass(frozen=True)
class Table:
    """The columns of a CSV file.

    Attributes:
        source: the file (or label) read, as named in messages.
        header: the column names in file order.
        numbers: numeric column name -> float values (NaN for an empty cell when allowed).
        texts: text column name -> stripped strings.
        meta: ``key -> value`` of the ``# key=value`` lines before the header.
        lines: the file line number (1-based) of each data row.
    """

    source: str
    header: tuple[str, ...]
    numbers: dict[str, np.ndarray] = field(default_factory=dict)
    texts: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, str] = field(default_factory=dict)
    lines: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def n_rows(self) -> int:
        """Number of data rows."""
        return int(self.lines.size)


def _show(cell: str) -> str:
    cell = cell.strip()
    return repr(cell) if len(cell) <= 40 else f"a {len(cell)}-character cell starting {cell[:20]!r}"


def _convert(
    source: str, name: str, cells: list[str], lines: np.ndarray, empty: str, finite: bool, label: str
) -> np.ndarray:
    """One column of cells as floats; the first bad cell raises with its row and line."""
    n = len(cells)
    try:
        longest = max(map(len, cells), default=0)
        if longest > MAX_NUMBER_CHARS or "_" in "".join(cells):  # float() takes "1_000"; CSV does not
            raise ValueError
        values = np.fromiter(map(float, cells), dtype=float, count=n)
    except ValueError:
        values = np.empty(n)
        for k, cell in enumerate(cells):
            text = cell.strip()
            if not text:
                if empty == "nan":
                    values[k] = math.nan
                    continue
                raise DataError(
                    f"{source}: {label} '{name}' row {k + 1}: expected a finite number, got an empty cell "
                    f"(line {lines[k]})"
                ) from None
            try:
                if len(text) > MAX_NUMBER_CHARS or "_" in text:
                    raise ValueError
                values[k] = float(text)
            except ValueError:
                raise DataError(
                    f"{source}: {label} '{name}' row {k + 1}: expected a finite number, got {_show(cell)} "
                    f"(line {lines[k]})"
                ) from None
            if finite and not math.isfinite(values[k]):
                break  # reported below, with the same words as the fast path
    if finite:
        blank = np.zeros(n, dtype=bool)
        if empty == "nan":
            blank = np.isnan(values) & np.fromiter((not c.strip() for c in cells), dtype=bool, count=n)
        bad = np.flatnonzero(~np.isfinite(values) & ~blank)
        if bad.size:
            k = int(bad[0])
            raise DataError(
                f"{source}: {label} '{name}' row {k + 1}: expected a finite number (not NaN or infinite), "
                f"got {_show(cells[k])} (line {lines[k]})"
            )
    return values


def parse_table(
    text: str,
    source: str,
    *,
    required: Sequence[str] = (),
    numeric: Sequence[str] | None = None,
    texts: Sequence[str] = (),
    empty: Literal["error", "nan"] = "error",
    ragged: Literal["error", "pad"] = "error",
    finite: bool = True,
    header: bool = True,
    min_rows: int = 1,
    expected: str = "a CSV table",
    label: str = "column",
) -> Table:
    """Parse CSV text into columns (see the module docstring for the form).

    Args:
        text: the file's content.
        source: the file name for messages.
        required: columns that must be present.
        numeric: the columns to return as numbers, when present (None: every column not
            in ``texts``).
        texts: the columns to return as text.
        empty: ``"error"`` refuses an empty numeric cell; ``"nan"`` reads it as NaN (sparse exports).
        ragged: ``"error"`` refuses a row whose width differs from the header's; ``"pad"``
            reads missing trailing cells as empty (a wider row is still refused).
        finite: refuse NaN and infinite numbers written in the file.
        header: False for a headerless file; columns are then named ``"0"``, ``"1"``...
        min_rows: the fewest data rows accepted.
        expected: what the file should be, for the messages.
        label: what a column is called in the messages (``"field"`` for the simulator's log).

    Raises:
        DataError: see the module docstring.
    """
    meta: dict[str, str] = {}
    body: list[str] = []
    numbers_of: list[int] = []
    seen_header = not header
    for i, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped.startswith("#"):
            if not seen_header:
                key, sep, value = stripped[1:].partition("=")
                if sep:
                    meta[key.strip()] = value.strip()
            continue
        if not stripped:
            continue
        if not seen_header:
            seen_header = True
        body.append(line)
        numbers_of.append(i)
    if not body:
        cols = f" with the columns {', '.join(required)}" if required else ""
        raise DataError(f"{source}: empty file (no header, no data); expected {expected}{cols}")
    rows: list[list[str]] = []
    try:
        rows.extend(csv.reader(body, strict=True))
    except csv.Error as exc:
        at = numbers_of[min(len(rows), len(numbers_of) - 1)]
        what = (
            f"a cell longer than {_CSV_FIELD_LIMIT} characters"
            if "field larger" in str(exc)
            else f"malformed CSV ({exc})"
        )
        raise DataError(f"{source}: line {at}: {what}; expected {expected}") from None
    if header:
        names = [h.strip() for h in rows[0]]
        data = rows[1:]
        lines = np.asarray(numbers_of[1:], dtype=int)
    else:
        names = [str(j) for j in range(len(rows[0]))]
        data = rows
        lines = np.asarray(numbers_of, dtype=int)
    dup = sorted({h for h in names if names.count(h) > 1})
    if dup:
        raise DataError(
            f"{source}: duplicate column(s) {', '.join(dup)} in the header; expected unique names"
        )
    missing = [c for c in required if c not in names]
    if missing:
        raise DataError(
            f"{source}: missing column(s) {', '.join(missing)}; expected a header with {', '.join(required)}"
        )
    width = len(names)
    widths = np.fromiter(map(len, data), dtype=int, count=len(data))
    wrong = np.flatnonzero(widths > width) if ragged == "pad" else np.flatnonzero(widths != width)
    if wrong.size:
        k = int(wrong[0])
        raise DataError(
            f"{source}: row {k + 1} has {widths[k]} fields; expected {width} ({', '.join(names)}) (line {lines[k]})"
        )
    if len(data) < min_rows:
        raise DataError(f"{source}: {len(data)} data row(s); expected at least {min_rows}")
    want_numbers = [c for c in (names if numeric is None else numeric) if c in names and c not in texts]
    out_numbers: dict[str, np.ndarray] = {}
    out_texts: dict[str, np.ndarray] = {}
    short = ragged == "pad" and bool(np.any(widths < width))
    for name in want_numbers:
        j = names.index(name)
        cells = [r[j] if j < len(r) else "" for r in data] if short else [r[j] for r in data]
        out_numbers[name] = _convert(source, name, cells, lines, empty, finite, label)
    for name in texts:
        if name in names:
            j = names.index(name)
            out_texts[name] = np.array([(r[j] if j < len(r) else "").strip() for r in data], dtype=str)
    return Table(source, tuple(names), out_numbers, out_texts, meta, lines)


def read_table(
    path: str | os.PathLike[str],
    *,
    max_bytes: int = DEFAULT_MAX_BYTES,
    lift: str = "max_bytes",
    **options: object,
) -> Table:
    """Read a CSV file (a regular file of at most ``max_bytes`` bytes) with :func:`parse_table`.

    Args:
        path: the file (only read).
        max_bytes: the size cap [bytes].
        lift: how the caller raises the cap (named in the message).
        **options: the keyword arguments of :func:`parse_table`.

    Raises:
        DataError: the file is unusable (:mod:`furuta_pin.files`) or malformed.
    """
    expected = str(options.get("expected", "a CSV table"))
    text = read_text(path, max_bytes=max_bytes, lift=lift, expected=expected)
    return parse_table(text, str(path), **options)  # type: ignore[arg-type]


def _quoted(cells: np.ndarray) -> np.ndarray:
    """Text cells, CSV-quoted where they hold a comma, a quote or a line break."""
    out = cells.astype(object)
    for k, c in enumerate(out):
        if any(ch in c for ch in ',"\r\n'):
            out[k] = '"' + c.replace('"', '""') + '"'
    return out


def write_table(
    path: str | os.PathLike[str],
    columns: Mapping[str, np.ndarray | Sequence[object]],
    *,
    formats: Mapping[str, str] | None = None,
    default_format: str = ".10g",
    comments: Iterable[tuple[str, str]] = (),
) -> Path:
    """Write columns as CSV that :func:`read_table` reads back; returns the path.

    Args:
        path: the output file (the caller has checked it is no input).
        columns: name -> values, in the order given; a column of strings is written as text.
        formats: name -> a format spec such as ``".6f"`` (default ``default_format``).
        default_format: the spec of the numeric columns not in ``formats``.
        comments: ``(key, value)`` pairs written as ``# key=value`` lines before the header.

    Raises:
        DataError: columns of unequal lengths.
        OSError: the file cannot be written.
    """
    formats = dict(formats or {})
    cells: list[np.ndarray] = []
    n = None
    for name, values in columns.items():
        arr = np.asarray(values)
        if arr.ndim != 1:
            arr = arr.reshape(-1)
        if n is None:
            n = arr.size
        elif arr.size != n:
            raise DataError(f"write_table: column '{name}' has {arr.size} values; expected {n}")
        if arr.dtype.kind in "USO":
            cells.append(_quoted(arr.astype(str)))
        else:
            cells.append(
                np.char.mod("%" + formats.get(name, default_format), arr.astype(float)).astype(object)
            )
    p = Path(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        for key, value in comments:
            fh.write(f"# {key}={value}\n")
        fh.write(",".join(columns) + "\n")
        if cells and n:
            fh.write("\n".join(map(",".join, zip(*cells))))
            fh.write("\n")
    return p
