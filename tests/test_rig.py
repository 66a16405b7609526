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


def test_qube_is_voltage_driven_with_quansers_damping():
    """The QUBE-Servo 2 preset: voltage drive at +-10 V, km = 0.042, Rm = 8.4, Dr = 1e-3, Dp = 5e-5, stall km V / Rm."""
    rig = get_rig("qube_servo2")
    assert rig.drive == "voltage" and rig.voltage_limit == 10.0
    assert (rig.motor_km, rig.motor_r, rig.arm_damping, rig.pend_damping) == (0.042, 8.4, 1.0e-3, 5.0e-5)
    assert rig.torque_limit == pytest.approx(0.042 * 10.0 / 8.4, rel=1e-15)
    assert rig.motor_km**2 / rig.motor_r == pytest.approx(2.1e-4, rel=1e-12)  # the back-EMF damping
    for name in ("arm_damping", "pend_damping", "drive", "torque_limit"):
        assert rig.sources.get(name), name
    # the arm's mr Lr^2 / 3 is a uniform-rod derivation, not a manual value
    assert "derived (uniform rod" in rig.sources["arm_inertia"]
    assert "qube3_rotpen_param.m" in rig.sources["arm_damping"] and "br = 1e-3" in rig.sources["arm_damping"]
    assert "derived" in rig.sources["torque_limit"]


def test_kasahara_limit_is_unknown_and_says_so():
    """Kasahara names no motor: the preset has no torque limit and its source says the limit is unknown."""
    rig = get_rig("kasahara")
    assert math.isinf(rig.torque_limit) and rig.drive == "torque"
    assert rig.sources["torque_limit"].startswith("unknown")


@pytest.mark.parametrize(
    ("rig", "field", "words"),
    [
        ("acosta", "arm_inertia", "uniform-rod assumption"),
        ("acosta", "arm_com", "uniform-rod assumption"),
        ("qube_servo2", "arm_com", "derived: uniform rod"),
        ("qube_servo2", "pend_com", "derived: uniform rod"),
        ("qube_servo2", "pend_inertia", "derived: uniform thin rod"),
        ("qube_servo2", "ts", "not from a document"),
        ("kasahara", "pend_com", "assumed"),
        ("kasahara", "encoder_ppr", "assumed"),
        ("acosta", "ts", "not printed"),
    ],
)
def test_assumed_and_derived_values_say_so(rig, field, words):
    """Each preset value that no document prints says how it was obtained (assumption, derivation)."""
    assert words in get_rig(rig).sources[field]


@pytest.mark.parametrize(("field", "value"), [("drive", "current"), ("arm_damping", -1e-3)])
def test_bad_drive_or_damping_is_refused(field, value):
    """An unknown drive or a negative arm damping raises RigError naming the field."""
    with pytest.raises(RigError, match=field):
        get_rig().replace(**{field: value})


def test_voltage_drive_needs_a_motor():
    """drive='voltage' without km, R or a finite voltage limit raises RigError naming 'drive'."""
    with pytest.raises(RigError, match="'drive' is 'voltage'"):
        get_rig("kasahara").replace(drive="voltage")


def test_sources_are_read_only_and_survive_copies():
    """``Rig.sources`` refuses mutation, presets share no mutable dict, and pickle/deepcopy/replace keep it equal."""
    import copy
    import pickle

    given = {"arm_inertia": "a citation"}
    rig = dataclasses.replace(get_rig("acosta"), sources=given)
    given["arm_inertia"] = "changed after construction"
    assert rig.sources["arm_inertia"] == "a citation"
    with pytest.raises(TypeError):
        rig.sources["arm_inertia"] = "x"  # type: ignore[index]  # the mutation under test
    for preset in PRESETS.values():
        with pytest.raises(TypeError):
            preset.sources["ts"] = "x"  # type: ignore[index]  # the mutation under test
    original = get_rig("qube_servo2")
    for twin in (
        pickle.loads(pickle.dumps(original)),
        copy.deepcopy(original),
        dataclasses.replace(original),
    ):
        assert twin == original and hash(twin) == hash(original)
        assert dict(twin.sources) == dict(original.sources) and len(twin.sources) == len(original.sources) > 5
        with pytest.raises(TypeError):
            twin.sources["ts"] = "x"  # type: ignore[index]  # the mutation under test
    with pytest.raises(RigError, match="'sources'"):
        dataclasses.replace(original, sources=["not", "a", "mapping"])  # type: ignore[arg-type]  # bad input under test
