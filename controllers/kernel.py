"""Control laws as compiled kernels: the one form both the simulator and the batched rollouts run.

A controller that can be compiled states its law once, as a pure function

    law(prm, mem, t, theta_arm, theta_pend, dtheta_arm, dtheta_pend) -> u

decorated with :func:`njit` (numba when installed, else the plain Python function),
with ``prm`` a float vector of its parameters and ``mem`` a float vector of its
memory (the supervisor's mode, upright target and catch time). The controller's
``__call__`` calls that function on one measured state; the batched rollouts of
:mod:`furuta_pin.sim.compiled` call the same function for every state inside one
compiled loop. The fast path composes kernels and knows no controller class: it
asks :func:`kernel_of` and receives a :class:`Kernel`.

A law returns ``nan`` where it is undefined (the denominator of (15.10) at or below
zero): the controller's ``__call__`` turns that into a :class:`ControllerError`
naming the state, the rollout into an error reported with its state.

Memory layout: the first :data:`N_MEM` slots are shared by every kernel,
``mem[MEM_MODE]`` (0 swing-up / 1 balance), ``mem[MEM_TARGET]`` (the caught upright
[rad]), ``mem[MEM_T_CATCH]`` (the time of the last catch [s], ``nan`` before) and
``mem[MEM_ARM_TARGET]`` (the arm reference the stabiliser regulates to after the catch [rad]).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, TypeVar, cast

import numpy as np

from furuta_pin.errors import ControllerError

__all__ = [
    "MEM_ARM_TARGET",
    "MEM_MODE",
    "MEM_TARGET",
    "MEM_T_CATCH",
    "N_MEM",
    "ZERO",
    "Kernel",
    "has_numba",
    "initial_memory",
    "kernel_of",
    "njit",
    "zero_law",
]

MEM_MODE, MEM_TARGET, MEM_T_CATCH, MEM_ARM_TARGET = 0, 1, 2, 3
N_MEM = 4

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


def initial_memory() -> np.ndarray:
    """A fresh memory vector: swing-up mode, target 0, no catch yet."""
    mem = np.zeros(N_MEM)
    mem[MEM_T_CATCH] = math.nan
    return mem


@dataclass(frozen=True)
class Kernel:
    """A compiled control law and its parameters.

    Attributes:
        law: ``law(prm, mem, t, a, p, da, dp) -> u`` [N m] (see the module docstring).
        params: the parameter vector ``prm`` (float64, contiguous).
        modes: the controller's mode names for ``mem[MEM_MODE]`` = 0 and 1 (logged by the simulator).
        restore: called with the final memory after a compiled run, to leave the controller
            in the state a per-sample run would have left it (``None``: stateless).
        name: a label.
    """

    law: Callable[..., float]
    params: np.ndarray
    modes: tuple[str, str]
    restore: Callable[[np.ndarray], None] | None = field(default=None, compare=False)
    name: str = "kernel"

    def __post_init__(self) -> None:
        prm = np.ascontiguousarray(np.asarray(self.params, dtype=float).reshape(-1))
        if np.any(np.isnan(prm)):
            raise ControllerError(
                f"kernel {self.name!r}: parameters must be numbers (inf allowed), got {prm.tolist()}"
            )
        object.__setattr__(self, "params", prm)


@njit
def zero_law(
    prm: np.ndarray,
    mem: np.ndarray,
    t: float,
    a: float,
    p: float,
    va: float,
    vp: float,  # noqa: ARG001 - the kernel signature
) -> float:
    """No torque (the free motion)."""
    return 0.0


#: The free motion as a kernel (no controller).
ZERO = Kernel(zero_law, np.zeros(1), ("free", "free"), name="zero")


def kernel_of(controller: object) -> Kernel | None:
    """The controller's :class:`Kernel`, or ``None`` when it has none (or is a kernel already: itself)."""
    if isinstance(controller, Kernel):
        return controller
    make = getattr(controller, "kernel", None)
    if make is None:
        return None
    kernel: Kernel | None = make()
    return kernel
