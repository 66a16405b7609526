"""Control laws as compiled kernels: the one form both the simulator and the batched rollouts run.

A controller that can be compiled states its law once, as a pure function

    law(prm, mem, t, theta_arm, theta_pend, dtheta_arm, dtheta_pend) -> u

decorated with :func:`njit` (:mod:`furuta_pin.jit`: numba when installed, else the plain Python function),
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

import numpy as np

from furuta_pin.errors import ControllerError
from furuta_pin.jit import has_numba, njit, numba_module

__all__ = [
    "MEM_ARM_TARGET",
    "MEM_MODE",
    "MEM_TARGET",
    "MEM_T_CATCH",
    "N_MEM",
    "ZERO",
    "Kernel",
    "compile_composed",
    "has_numba",
    "initial_memory",
    "kernel_of",
    "njit",
    "wrap_kernel",
    "zero_law",
]

MEM_MODE, MEM_TARGET, MEM_T_CATCH, MEM_ARM_TARGET = 0, 1, 2, 3
N_MEM = 4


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
        memory: the initial memory (``None``: :func:`initial_memory`); a law with its own
            state (an integrator) keeps it after the first :data:`N_MEM` shared slots.
        fresh: the memory of the controller just after its ``reset()`` (``None``: :attr:`memory`), which
            a composing law (the supervisor's, on a fall) sets back.
    """

    law: Callable[..., float]
    params: np.ndarray
    modes: tuple[str, str]
    restore: Callable[[np.ndarray], None] | None = field(default=None, compare=False)
    name: str = "kernel"
    memory: np.ndarray | None = field(default=None, compare=False)
    fresh: np.ndarray | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        prm = np.ascontiguousarray(np.asarray(self.params, dtype=float).reshape(-1))
        if np.any(np.isnan(prm)):
            raise ControllerError(
                f"kernel {self.name!r}: parameters must be numbers (inf allowed), got {prm.tolist()}"
            )
        object.__setattr__(self, "params", prm)
        if self.memory is not None:
            mem = np.ascontiguousarray(np.asarray(self.memory, dtype=float).reshape(-1))
            if mem.size < N_MEM:
                raise ControllerError(f"kernel {self.name!r}: memory needs >= {N_MEM} slots, got {mem.size}")
            object.__setattr__(self, "memory", mem)

    def initial(self) -> np.ndarray:
        """A fresh copy of the kernel's initial memory."""
        return initial_memory() if self.memory is None else self.memory.copy()

    def after_reset(self) -> np.ndarray:
        """A copy of the memory just after the controller's ``reset()`` (:attr:`fresh`, else :meth:`initial`)."""
        return self.initial() if self.fresh is None else np.array(self.fresh, dtype=float)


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


def _defining_class(cls: type, attribute: str) -> type | None:
    """The first class in ``cls``'s method resolution order that defines ``attribute`` itself."""
    return next((c for c in cls.__mro__ if attribute in c.__dict__), None)


def kernel_of(controller: object) -> Kernel | None:
    """The controller's :class:`Kernel`, or ``None`` when it has none (or is a kernel already: itself).

    A subclass that overrides ``__call__`` but inherits ``kernel`` has none: the inherited kernel
    states its parent's law, not the one the subclass runs.
    """
    if isinstance(controller, Kernel):
        return controller
    make = getattr(controller, "kernel", None)
    if make is None:
        return None
    owner_kernel = _defining_class(type(controller), "kernel")
    owner_call = _defining_class(type(controller), "__call__")
    if owner_kernel is not None and owner_call is not None and not issubclass(owner_kernel, owner_call):
        return None
    kernel: Kernel | None = make()
    return kernel


def compile_composed(fn: Callable[..., float]) -> Callable[..., float]:
    """A law composed of other kernels' laws (a closure), compiled by numba when installed (uncached)."""
    if not has_numba():
        return fn
    compiled: Callable[..., float] = numba_module().njit(fn)
    return compiled


def wrap_kernel(
    inner: Kernel,
    law: Callable[..., float],
    head: Callable[[int], np.ndarray],
    extra: np.ndarray,
    restore: Callable[[np.ndarray], None],
    name: str,
) -> Kernel:
    """A wrapper's kernel around ``inner``: its own parameters first, its own memory after the inner one's.

    Args:
        inner: the wrapped controller's kernel.
        law: the wrapper's composed law (it reads its parameters ahead of the inner ones).
        head: the wrapper's parameters, given the index of its first memory slot.
        extra: the wrapper's initial memory, appended to the inner kernel's.
        restore: takes the wrapper's memory slots after a compiled run (the inner kernel restores its own).
        name: a label.
    """
    mem = inner.initial()
    slot = mem.size
    restore_inner = inner.restore

    def restore_all(m: np.ndarray) -> None:
        if restore_inner is not None:
            restore_inner(m[:slot])
        restore(m[slot:])

    return Kernel(
        law,
        np.concatenate((head(slot), inner.params)),
        inner.modes,
        restore=restore_all,
        name=name,
        memory=np.append(mem, extra),
    )
