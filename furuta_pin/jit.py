"""The one compile decorator of the package: numba's ``njit(cache=True)``, or the plain function without numba.

Kernels below the controllers (plant components) and above them (control laws, the compiled
simulator) are compiled with :func:`njit`, so every kernel is cached on disk the same way and
the package still runs, as plain Python with the same arithmetic, where numba is missing.
Compilation is lazy: a kernel compiles on its first call, never at import.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar, cast

__all__ = ["has_numba", "njit"]

_nb: ModuleType | None
try:  # numba is a core dependency; without it the kernels run as plain Python (same arithmetic).
    import numba as _nb

    _HAS_NUMBA = True
except ImportError:  # pragma: no cover - depends on the environment
    _nb = None
    _HAS_NUMBA = False


def has_numba() -> bool:
    """Whether the kernels are compiled (numba installed)."""
    return _HAS_NUMBA


_F = TypeVar("_F", bound=Callable[..., Any])


def njit(fn: _F) -> _F:
    """Compile a kernel with numba (``cache=True``, no fast-math), or return it unchanged without numba."""
    if not _HAS_NUMBA or _nb is None:  # pragma: no cover - depends on the environment
        return fn
    return cast(_F, _nb.njit(cache=True)(fn))  # the compiled dispatcher has the function's signature
