"""The one compile decorator of the package: numba's ``njit(cache=True)``, or the plain function without numba.

Kernels below the controllers (plant components) and above them (control laws, the compiled
simulator) are compiled with :func:`njit`, so every kernel is cached on disk the same way and
the package still runs, as plain Python with the same arithmetic, where numba is missing.

Compilation is lazy, and so is numba itself: :func:`njit` returns a :class:`LazyKernel` that
imports numba and compiles on its first call (from Python, or as a global or closure variable of
another kernel being compiled), so ``import furuta_pin`` and a run that never enters a kernel do
not import numba (about 0.2 s). :func:`compiled` gives the dispatcher itself, for a kernel passed
as an argument (a first-class function) to a compiled loop.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar, cast

__all__ = ["LazyKernel", "compiled", "has_numba", "njit", "numba_module"]

_HAS_NUMBA = importlib.util.find_spec("numba") is not None  # found, not imported
_nb: ModuleType | None = None


def has_numba() -> bool:
    """Whether the kernels are compiled (numba installed; checking does not import it)."""
    return _HAS_NUMBA


def numba_module() -> ModuleType:
    """numba, imported on the first compiled use (and taught to type a :class:`LazyKernel`)."""
    global _nb
    if _nb is None:
        import numba
        from numba.extending import typeof_impl

        @typeof_impl.register(LazyKernel)
        def _typeof_lazy(value: LazyKernel, context: object) -> object:
            # a kernel named in another kernel is typed as the dispatcher it compiles to
            return numba.typeof(value.dispatcher())  # type: ignore[no-untyped-call]  # numba is untyped

        _nb = numba
    return _nb


class LazyKernel:
    """A kernel compiled on first use: calls go to numba's ``njit(cache=True)`` dispatcher of ``py_func``.

    Attributes:
        py_func: the plain Python function (as on a numba dispatcher).
    """

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.py_func = fn
        self._dispatcher: Callable[..., Any] | None = None
        functools.update_wrapper(self, fn)

    def dispatcher(self) -> Callable[..., Any]:
        """The compiled dispatcher (numba imported and the function wrapped now, compiled on its first call)."""
        if self._dispatcher is None:
            self._dispatcher = numba_module().njit(cache=True)(self.py_func)
        return self._dispatcher

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        """The compiled function's value (compiled for these argument types on first sight)."""
        return self.dispatcher()(*args, **kwargs)

    def __reduce__(self) -> tuple[Callable[[str, str], Any], tuple[str, str]]:
        # by reference, like the function it wraps (a worker process imports the module)
        return _by_name, (self.py_func.__module__, self.py_func.__qualname__)

    def __repr__(self) -> str:
        return f"LazyKernel({self.py_func.__module__}.{self.py_func.__qualname__})"


def _by_name(module: str, qualname: str) -> Any:
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


_F = TypeVar("_F", bound=Callable[..., Any])


def njit(fn: _F) -> _F:
    """Compile a kernel with numba (``cache=True``, no fast-math) on first use, or return it unchanged without numba."""
    if not _HAS_NUMBA:  # pragma: no cover - depends on the environment
        return fn
    return cast(_F, LazyKernel(fn))  # called like the function (its compiled dispatcher)


def compiled(fn: _F) -> _F:
    """The compiled dispatcher of a :func:`njit` kernel (``fn`` itself when it is not lazy)."""
    if isinstance(fn, LazyKernel):
        return cast(_F, fn.dispatcher())
    return fn
