"""Input and output paths: regular-file checks, size-capped reads, outputs that never hit an input.

Every command line reads its inputs and plans its outputs through this module, so that

* an input is a regular file (a FIFO, a device such as ``/dev/zero``, a socket or a
  folder is refused before it is opened, so nothing blocks or reads without end), no
  larger than a stated cap (:data:`DEFAULT_MAX_BYTES` unless the caller raises it);
* an output never resolves to an input: the same path, a symlink to it or a hard
  link of it (same device and inode) is refused before any work;
* an output's folder exists (or can be created) and is writable, checked before any work;
* an output file that already exists is refused unless the caller allows replacing it
  (``overwrite``; a command line's ``--overwrite``): nothing is replaced by surprise.

Errors are :class:`PathError` (a :class:`~furuta_pin.errors.DataError`), one line naming
the file and the expected form. The caller says how a limit is lifted (``lift``), so
that a library call names its argument and a command line its flag.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable
from pathlib import Path

from furuta_pin.errors import DataError

__all__ = [
    "DEFAULT_MAX_BYTES",
    "PathError",
    "check_input",
    "check_output_dir",
    "check_output_file",
    "read_bytes",
    "read_text",
    "same_file",
]

DEFAULT_MAX_BYTES = 512 * 2**20  # [bytes] 512 MiB: a 1 kHz log of 10 columns for hours


class PathError(DataError):
    """An input or output path is unusable: missing, not a regular file, too large, or an input."""


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_input(
    path: str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES, lift: str = "max_bytes"
) -> Path:
    """Return ``path`` if it is a readable regular file of at most ``max_bytes`` bytes.

    ``os.stat`` follows symlinks and never blocks, so a FIFO or a device is refused
    before it is opened.

    Args:
        path: the input.
        max_bytes: the largest size accepted [bytes].
        lift: how the caller raises the cap (named in the message).

    Raises:
        PathError: missing, not a regular file, or larger than ``max_bytes``.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise PathError(f"{p}: cannot read: no such file; expected an existing regular file") from None
    except OSError as exc:
        raise PathError(
            f"{p}: cannot read ({exc.strerror or exc}); expected an existing regular file"
        ) from None
    if not stat.S_ISREG(st.st_mode):
        raise PathError(f"{p}: is {_kind(st.st_mode)}; expected a regular file")
    if st.st_size > max_bytes:
        raise PathError(
            f"{p}: {st.st_size} bytes is over the {max_bytes} byte limit for an input; "
            f"raise it with {lift} if the file really is that large"
        )
    return p


def read_bytes(
    path: str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES, lift: str = "max_bytes"
) -> bytes:
    """The content of a regular file of at most ``max_bytes`` bytes (checked by :func:`check_input`).

    The read itself is capped too (a file that grows while being read is refused).

    Raises:
        PathError: see :func:`check_input`; or the file grew past the cap.
    """
    p = check_input(path, max_bytes=max_bytes, lift=lift)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # swapped after the check
                raise PathError(f"{p}: is not a regular file; expected a regular file")
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise PathError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise PathError(f"{p}: more than {max_bytes} bytes; raise the limit with {lift}")
    return data


def read_text(
    path: str | os.PathLike[str],
    *,
    max_bytes: int = DEFAULT_MAX_BYTES,
    lift: str = "max_bytes",
    expected: str = "UTF-8 text",
) -> str:
    """The content of a regular UTF-8 text file (a leading byte-order mark is dropped).

    Raises:
        PathError: see :func:`read_bytes`.
        DataError: the bytes are not UTF-8; the message names the file and the offset.
    """
    data = read_bytes(path, max_bytes=max_bytes, lift=lift)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(
            f"{Path(path)}: byte 0x{data[exc.start]:02x} at offset {exc.start} is not UTF-8; expected {expected}"
        ) from None


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether two paths name the same file: equal once resolved (symlinks), or the same inode (hard links)."""
    pa, pb = Path(a), Path(b)
    if os.path.realpath(pa) == os.path.realpath(pb):
        return True
    try:
        sa, sb = os.stat(pa), os.stat(pb)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _writable_folder(folder: Path, label: str) -> None:
    """Refuse unless ``folder`` is a writable directory, or can be created under a writable one."""
    probe = folder
    while not probe.exists():
        if probe.is_symlink():  # a dangling symlink
            raise PathError(f"{label}: {probe} is a broken symbolic link; expected a folder")
        parent = probe.parent
        if parent == probe:
            break
        probe = parent
    if not probe.is_dir():
        raise PathError(f"{label}: {probe} is not a directory; expected a folder to write into")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise PathError(f"{label}: folder {probe} is not writable")


def check_output_file(
    path: str | os.PathLike[str],
    inputs: Iterable[str | os.PathLike[str]] = (),
    *,
    label: str = "output",
    create_parent: bool = False,
    overwrite: bool = False,
    allow: str = "overwrite=True",
) -> Path:
    """Return ``path`` if it can be written and is none of ``inputs``; nothing is written.

    Args:
        path: the file to be written.
        inputs: every file the same run reads.
        label: what the path is, for the message (a command line passes its flag).
        create_parent: the writer creates a missing parent folder (then its nearest existing
            ancestor must be writable); otherwise the parent must exist.
        overwrite: an existing file may be replaced (never an input).
        allow: how the caller allows replacing it (named in the message).

    Raises:
        PathError: the path is an input (same file, symlink or hard link), a folder, a
            non-regular file, an existing file without ``overwrite``, or its folder is
            missing or not writable.
    """
    p = Path(path)
    for src in inputs:
        if same_file(p, src):
            raise PathError(f"{label} {p} is the input file {src}; expected a different output path")
    if p.is_dir():
        raise PathError(f"{label} {p} is a directory; expected a file name such as {p / 'out'}")
    if p.exists() and not p.is_file():
        raise PathError(f"{label} {p} exists and is not a regular file; expected a file path")
    if p.exists() and not overwrite:
        raise PathError(f"{label} {p}: exists; expected a new file ({allow} replaces it)")
    if p.exists() and not os.access(p, os.W_OK):
        raise PathError(f"{label} {p} exists and is not writable")
    parent = p.parent if str(p.parent) else Path(".")
    if not create_parent and not parent.is_dir():
        raise PathError(f"{label} {p}: folder {parent} does not exist")
    _writable_folder(parent, f"{label} {p}")
    return p


def check_output_dir(
    folder: str | os.PathLike[str],
    files: Iterable[str] = (),
    inputs: Iterable[str | os.PathLike[str]] = (),
    *,
    label: str = "output folder",
    overwrite: bool = False,
    allow: str = "overwrite=True",
) -> Path:
    """Return ``folder`` if it is (or can be created as) a writable folder whose ``files`` are no input.

    Args:
        folder: where the outputs go (created later by the writer if missing).
        files: the names the run will write inside it.
        inputs: every file the same run reads.
        label: what the folder is, for the message.
        overwrite: existing ``files`` may be replaced (never an input).
        allow: how the caller allows replacing them (named in the message).

    Raises:
        PathError: not a folder, not writable, one of its outputs is an input, or one
            exists without ``overwrite``.
    """
    d = Path(folder)
    if d.exists() and not d.is_dir():
        raise PathError(f"{label} {d} is not a directory; expected a folder")
    _writable_folder(d, label)
    for name in files:
        target = d / name
        for src in inputs:
            if same_file(target, src):
                raise PathError(f"{label} {d} would overwrite the input file {src} with {name}")
        if target.is_dir():
            raise PathError(f"{label} {d}: {target} is a directory; expected room for the file {name}")
        if target.exists() and not target.is_file():
            raise PathError(
                f"{label} {d}: {target} exists and is not a regular file; expected room for {name}"
            )
        if target.exists() and not overwrite:
            raise PathError(f"{label} {d}: {target} exists; expected a new file ({allow} replaces it)")
    return d
