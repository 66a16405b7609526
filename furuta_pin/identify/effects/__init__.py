"""The effect library: one module per effect, found by name.

Every module of this package that defines ``EFFECT`` (an instance of
:class:`furuta_pin.identify.effects.base.Effect`) is an effect; :func:`registry`
returns them by name, the ten of :data:`LIBRARY` (docs/identification.md) first, in a fixed order.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext

__all__ = ["LIBRARY", "Design", "Effect", "EffectContext", "SimContext", "get_effect", "registry"]

LIBRARY: tuple[str, ...] = (
    "viscous_arm",
    "coulomb_arm",
    "lugre_arm",
    "viscous_pendulum",
    "torque_gain",
    "input_delay",
    "arm_spring",
    "pendulum_offset",
    "base_tilt",
    "motor_electrical",
)


@functools.cache
def _discovered() -> tuple[tuple[str, Effect], ...]:
    """(name, effect) of every effect module, the library's order first; immutable, so safe to share."""
    found: dict[str, Effect] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name == "base":
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        effect = getattr(module, "EFFECT", None)
        if isinstance(effect, Effect):
            found[effect.name] = effect
    ordered = [(name, found.pop(name)) for name in LIBRARY if name in found]
    return tuple(ordered + [(name, found[name]) for name in sorted(found)])


def registry() -> dict[str, Effect]:
    """All effects by name: the library's order, then any added module alphabetically.

    The dict is the caller's own: changing it changes no other caller's.
    """
    return dict(_discovered())


def get_effect(name: str) -> Effect:
    """One effect by name.

    Raises:
        KeyError: unknown name (the message lists the known ones).
    """
    reg = registry()
    if name not in reg:
        raise KeyError(f"unknown effect {name!r}; known: {', '.join(reg)}")
    return reg[name]
