"""The importers' CSV sources as float columns, through the package's one reader :mod:`furuta_pin.table`.

Row 1 is the first line after the header. Empty cells become NaN (sparse exports) and
short rows are padded with empty cells; a cell that is not a number, or a row wider
than the header, raises :class:`DataError` naming the file, column and row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from furuta_pin.files import DEFAULT_MAX_BYTES
from furuta_pin.table import read_table as _read

__all__ = ["read_table"]


def read_table(
    path: Path,
    wanted: list[str],
    required: list[str],
    header: bool = True,
    *,
    max_bytes: int = DEFAULT_MAX_BYTES,
    lift: str = "max_bytes",
) -> dict[str, np.ndarray]:
    """The ``wanted`` columns of a CSV file as floats (NaN where empty).

    Args:
        path: the file (only read; a regular file of at most ``max_bytes`` bytes).
        wanted: column names to return when present.
        required: names that must be present.
        header: False for a headerless file; columns are then named ``"0"``, ``"1"``...
        max_bytes: the size cap [bytes].
        lift: how the caller raises the cap (named in the message).

    Raises:
        DataError: unreadable file, a missing required column, a non-numeric cell.
    """
    table = _read(
        path,
        max_bytes=max_bytes,
        lift=lift,
        required=required,
        numeric=wanted,
        empty="nan",
        ragged="pad",
        header=header,
        min_rows=0,
        expected="a CSV table",
    )
    return table.numbers
