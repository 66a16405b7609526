"""Tests of the Rig dataclass and its presets."""

from __future__ import annotations

import dataclasses
import math

import pytest

from furuta_pin import PRESETS, Rig, RigError, get_rig, preset_names
from furuta_pin.errors import FurutaError


def test_presets_are_valid_and_default_first():
    """Every preset validates, and the default (textbook) rig is listed first."""
    assert preset_names()[0] == "hernandez_guzman"
    assert set(preset_names()) == {"hernandez_guzman", "acosta", "kasahara", "qube_servo2"}
    for rig in PRESETS.values():
        assert rig.link_arm_izz() >= 0.0


def test_textbook_preset_equals_table_15_1():
    """The default rig carries Table 15.1's numbers exactly."""
    rig = get_rig()
    assert (rig.pend_com, rig.arm_length, rig.pend_mass, rig.J1, rig.arm_inertia, rig.g) == (
        0.129,
        0.1550,
        0.02218,
        0.0001845,
        0.00023849,
        9.81,
    )
    assert rig.counts_per_rev == (1600, 4000)
    assert rig.torque_limit == pytest.approx(0.0368 * 2.5, rel=1e-15)


def test_acosta_preset_from_table_1():
    """The acosta rig's arm inertia is motor + uniform arm about its end (Table 1)."""
    rig = get_rig("acosta")
    assert rig.arm_inertia == pytest.approx(0.0012 + 0.2869 * 0.235**2 / 3, rel=1e-15)
    assert rig.pend_inertia_pivot == pytest.approx(0.0679 * 0.14**2 / 3, rel=1e-14)


def test_every_numeric_preset_field_has_a_source():
    """Each preset cites a source for every inertial and geometric field."""
    for rig in PRESETS.values():
        for name in ("arm_inertia", "arm_length", "pend_mass", "pend_com", "pend_inertia", "ts"):
            assert rig.sources.get(name), f"{rig.name}: no source for {name}"


@pytest.mark.parametrize(
    "field, value",
    [
        ("arm_length", -0.1),
        ("pend_mass", 0.0),
        ("pend_com", float("nan")),
        ("arm_inertia", -1e-4),
        ("arm_mass", -0.01),
        ("g", 0.0),
        ("ts", -0.01),
    ],
)
def test_non_physical_field_raises_naming_it(field, value):
    """A negative or zero length, mass or inertia raises a RigError naming the field."""
    with pytest.raises(RigError, match=f"'{field}'") as info:
        get_rig().replace(**{field: value})
    assert isinstance(info.value, ValueError) and isinstance(info.value, FurutaError)
    assert "\n" not in str(info.value)


def test_inertia_triangle_inequality_is_enforced():
    """A pendulum inertia that breaks the triangle inequality is rejected."""
    with pytest.raises(RigError, match="triangle inequality"):
        get_rig().replace(pend_inertia=(3e-4, 1e-4, 1e-4))
    with pytest.raises(RigError, match="three numbers"):
        get_rig().replace(pend_inertia=(1e-4, 1e-4))


def test_arm_inertia_must_cover_its_own_mass():
    """I0 smaller than arm_mass * arm_com^2 is inconsistent and raises."""
    rig = get_rig()
    with pytest.raises(RigError, match="arm_mass"):
        rig.replace(arm_inertia=0.5 * rig.arm_mass * rig.arm_com**2)


def test_unknown_rig_lists_valid_names():
    """An unknown preset name raises and lists every valid name."""
    with pytest.raises(RigError) as info:
        get_rig("nope")
    for name in PRESETS:
        assert name in str(info.value)


def test_rig_is_frozen_and_planar_switch():
    """Rigs are immutable; planar() changes only the inertia assumption."""
    rig = get_rig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        rig.arm_length = 1.0  # type: ignore[misc]
    planar = rig.planar()
    assert planar.inertia_model == "planar" and planar.physical() == rig
    assert math.isclose(planar.J1, rig.J1)
    with pytest.raises(RigError, match="inertia_model"):
        rig.replace(inertia_model="flat")


def test_rig_constructor_requires_name():
    """A rig with an empty name is rejected."""
    kwargs = {f.name: getattr(get_rig(), f.name) for f in dataclasses.fields(Rig)}
    kwargs["name"] = ""
    with pytest.raises(RigError, match="'name'"):
        Rig(**kwargs)
