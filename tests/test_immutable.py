"""Module-level state is read-only or caller-owned: the controllers' gain tables and the effect registry."""

from __future__ import annotations

import pytest

from furuta_pin.controllers.registry import ASTROM_GAINS, SPEED_GRADIENT_GAINS, TEXTBOOK_SETTINGS
from furuta_pin.identify.effects import LIBRARY, get_effect, registry


def test_gain_tables_refuse_mutation():
    """Every gain table of the registry, and each per-rig row, raises TypeError on assignment or deletion."""
    tables = [ASTROM_GAINS, SPEED_GRADIENT_GAINS, TEXTBOOK_SETTINGS, *SPEED_GRADIENT_GAINS.values()]
    for table in tables:
        key = next(iter(table))
        with pytest.raises(TypeError):
            table[key] = table[key]  # type: ignore[index]  # the mutation under test
        with pytest.raises(TypeError):
            del table[key]  # type: ignore[attr-defined]  # the mutation under test
    assert ASTROM_GAINS["k"] == 60.0 and SPEED_GRADIENT_GAINS["acosta"]["e_margin"] == 0.065


def test_effect_registry_is_the_callers_own():
    """A caller that empties its registry() dict leaves the next caller's and get_effect's intact, in LIBRARY order."""
    first = registry()
    assert tuple(first)[: len(LIBRARY)] == LIBRARY
    first.clear()
    second = registry()
    assert tuple(second)[: len(LIBRARY)] == LIBRARY and second is not first
    assert get_effect("lugre_arm") is second["lugre_arm"]
