"""Tests of the URDF writer and the checking loader: refusals, declarations, namespaces, presets."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from furuta_pin import PRESETS, URDFError, load_model
from furuta_pin.description.urdf import load_description, preset_urdf_path, write_urdf
from furuta_pin.model.dynamics import FurutaModel, preset_model


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_checked_in_urdf_equals_regenerated(name):
    """Each preset URDF in urdf/ is byte-identical to the generator's output."""
    assert preset_urdf_path(name).read_text(encoding="utf-8") == write_urdf(PRESETS[name])


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_file_model_equals_rig_model(name):
    """The model loaded from the shipped URDF file equals the one built from the rig."""
    a, b = preset_model(name), FurutaModel.from_rig(PRESETS[name])
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, v, u = rng.uniform(-4, 4, 2), rng.uniform(-30, 30, 2), rng.uniform(-1, 1, 2)
        np.testing.assert_array_equal(a.aba(q, v, u), b.aba(q, v, u))


def test_package_finds_urdfs_from_any_working_directory(tmp_path):
    """An installed package loads its preset URDFs with an unrelated working directory."""
    code = (
        "from furuta_pin.model.dynamics import preset_model; import numpy as np;"
        "m = preset_model('hernandez_guzman'); print(m.mass_matrix(np.zeros(2))[1, 1])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    rig = PRESETS["hernandez_guzman"]
    assert float(out.stdout) == pytest.approx(rig.J1 + rig.pend_mass * rig.pend_com**2, rel=1e-14)


def _hand_urdf(
    *,
    arm_axis="0 0 1",
    pend_axis="0 1 0",
    pend_com_z=-0.1,
    joint_type="continuous",
    extra_joint="",
    pend_inertia='ixx="1e-4" iyy="1e-4" izz="1e-6" ixy="0" ixz="0" iyz="0"',
    pend_mass="0.03",
    arm_inertial=True,
) -> str:
    arm_inertial_xml = (
        '<inertial><origin xyz="0.05 0 0"/><mass value="0.1"/>'
        '<inertia ixx="1e-5" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>'
        if arm_inertial
        else ""
    )
    return textwrap.dedent(
        f"""\
        <robot name="home_build">
          <link name="world"/>
          <joint name="motor" type="{joint_type}">
            <parent link="world"/><child link="rotor_arm"/>
            <origin xyz="0 0 0.3"/><axis xyz="{arm_axis}"/>
            <limit lower="-10" upper="10" effort="1" velocity="100"/>
          </joint>
          <link name="rotor_arm">{arm_inertial_xml}</link>
          <joint name="swing" type="{joint_type}">
            <parent link="rotor_arm"/><child link="rod"/>
            <origin xyz="0.12 0 0"/><axis xyz="{pend_axis}"/>
            <limit lower="-10" upper="10" effort="1" velocity="100"/>
          </joint>
          <link name="rod">
            <inertial><origin xyz="0 0 {pend_com_z}"/><mass value="{pend_mass}"/>
              <inertia {pend_inertia}/></inertial>
          </link>
          {extra_joint}
        </robot>
        """
    )


def test_hand_written_hanging_urdf_maps_zero_to_upright():
    """A URDF whose zero is hanging (any names, pendulum axis y) gets offset pi by 'auto'."""
    desc = load_description(xml=_hand_urdf())
    assert (desc.arm_joint, desc.pendulum_joint, desc.pendulum_link) == ("motor", "swing", "rod")
    assert desc.pendulum_offset == pytest.approx(math.pi)
    model = FurutaModel(desc)
    m, l, g = 0.03, 0.1, 9.81
    # Upright (theta_pend = 0) is the energy zero; hanging at rest is -2 m g l.
    assert model.energy(np.array([0.0, math.pi]), np.zeros(2)) == pytest.approx(-2 * m * g * l, rel=1e-12)
    # Gravity pushes the pendulum away from upright: g2 = -m g l sin(theta_pend) up to the axis sign.
    assert abs(model.gravity(np.array([0.0, 0.3]))[1]) == pytest.approx(m * g * l * math.sin(0.3), rel=1e-12)
    explicit = load_description(xml=_hand_urdf(), pendulum_zero="hanging")
    assert explicit.pendulum_offset == desc.pendulum_offset


def test_revolute_and_continuous_give_same_dynamics():
    """Revolute joints (nq = 1) and continuous joints (cos/sin) give identical dynamics on angles."""
    a = FurutaModel(load_description(xml=_hand_urdf(joint_type="revolute")))
    b = FurutaModel(load_description(xml=_hand_urdf(joint_type="continuous")))
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, v, u = rng.uniform(-3, 3, 2), rng.uniform(-30, 30, 2), rng.uniform(-1, 1, 2)
        np.testing.assert_allclose(a.aba(q, v, u), b.aba(q, v, u), rtol=1e-12, atol=1e-12)


def test_urdf_file_path_loads(tmp_path):
    """A hand-written URDF on disk loads through load_model."""
    path = tmp_path / "rig.urdf"
    path.write_text(_hand_urdf(pend_com_z=0.1))
    model = load_model(path)
    assert model.description.pendulum_offset == 0.0
    assert model.potential_energy(np.array([0.0, math.pi])) == pytest.approx(-2 * 0.03 * 9.81 * 0.1)


_FIXED_BOB = (
    '<joint name="bob_joint" type="fixed"><parent link="rod"/><child link="bob"/>'
    '<origin xyz="0 0 -0.2"/></joint><link name="bob"><inertial><mass value="{mass}"/>'
    "<inertia {inertia}/></inertial></link>"
)
_DIAG = 'ixx="1e-5" iyy="1e-5" izz="1e-6" ixy="0" ixz="0" iyz="0"'


@pytest.mark.parametrize(
    "xml, pattern",
    [
        (
            _hand_urdf(
                extra_joint='<joint name="tip" type="continuous"><parent link="rod"/>'
                '<child link="tip_l"/><axis xyz="1 0 0"/></joint><link name="tip_l"/>'
            ),
            r"exactly two rotary joints .*found 3: 'motor' \(continuous\), 'swing' \(continuous\), 'tip'",
        ),
        (_hand_urdf(joint_type="prismatic"), r"joint 'motor' is prismatic: a Furuta pendulum has two rotary"),
        (_hand_urdf(pend_mass="-0.1"), r"link 'rod' <mass value> must be >= 0 kg, got -0.1"),
        (
            _hand_urdf(pend_inertia='ixx="1e-4" iyy="-1e-4" izz="1e-6" ixy="0" ixz="0" iyz="0"'),
            r"link 'rod' <inertia> is not positive semi-definite",
        ),
        (
            _hand_urdf(pend_inertia='ixx="1e-4" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"'),
            r"link 'rod' <inertia> breaks the triangle inequality",
        ),
        (
            _hand_urdf(extra_joint=_FIXED_BOB.format(mass="-5", inertia=_DIAG)),
            r"link 'bob' <mass value> must be >= 0",
        ),
        (
            _hand_urdf(
                extra_joint=_FIXED_BOB.format(mass="0.1", inertia=_DIAG.replace('izz="1e-6"', 'izz="-1e-6"'))
            ),
            r"link 'bob' <inertia> is not positive semi-definite",
        ),
        (
            _hand_urdf(extra_joint=_FIXED_BOB.format(mass="0", inertia=_DIAG)),
            r"link 'bob' has mass 0 but a non-zero <inertia>",
        ),
        (_hand_urdf(pend_com_z="0.0"), r"centre of mass lies on the axis of joint 'swing'"),
        (_hand_urdf(pend_axis="0 0 0"), r"joint 'swing' <axis xyz> is zero"),
        (_hand_urdf(pend_axis="nan 1 0"), r"joint 'swing' <axis xyz> must be finite"),
        (
            _hand_urdf().replace('<origin xyz="0.12 0 0"/>', '<origin xyz="0.12 nan 0"/>'),
            r"joint 'swing' <origin xyz> must be finite",
        ),
        (
            _hand_urdf().replace('<origin xyz="0 0 0.3"/>', '<origin xyz="0 0 0.3" rpy="0 1"/>'),
            r"joint 'motor' <origin rpy> must be 3 numbers",
        ),
        (
            _hand_urdf(joint_type="revolute").replace(
                '<limit lower="-10" upper="10" effort="1" velocity="100"/>', "", 1
            ),
            r"joint 'motor' is revolute without <limit>: add a <limit lower upper effort velocity> or make it continuous",
        ),
        (
            _hand_urdf().replace('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><dynamics/>'),
            r"joint 'swing' <dynamics> needs a damping or a friction",
        ),
        (
            _hand_urdf().replace('effort="1"', 'effort="0"', 1),
            r"joint 'motor' \(the arm\) declares <limit effort=\"0\">",
        ),
        (
            _hand_urdf().replace('effort="1"', 'effort="-1"', 1),
            r"joint 'motor' <limit effort velocity> must be >= 0",
        ),
        (
            _hand_urdf().replace('<child link="rod"/>', '<child link="rdo"/>'),
            r"joint 'swing' names child link 'rdo', which is not declared",
        ),
        (_hand_urdf().replace('type="continuous"', 'type="hinge"', 1), r"joint 'motor' has type 'hinge'"),
        (
            _hand_urdf().replace("<robot", "<mujoco").replace("</robot>", "</mujoco>"),
            r"not a URDF: the root element is <mujoco>, expected <robot>",
        ),
        ("<robot><link", r"not well-formed XML"),
        (
            _hand_urdf().replace('<link name="rod">', '<link name="rotor_arm"/><link name="rod">'),
            r"link 'rotor_arm' is declared twice",
        ),
        (
            _hand_urdf().replace('<joint name="swing"', '<joint name="motor"'),
            r"joint 'motor' is declared twice",
        ),
        (
            _hand_urdf().replace('<link name="world"/>', '<link name="world"/><link name="stray"/>'),
            r"one root link; found 2 roots: 'world', 'stray'",
        ),
        (
            _hand_urdf(
                arm_inertial=False,
                pend_mass="0",
                pend_inertia='ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"',
            ),
            r"joint 'swing' \(the pendulum\) moves no mass",
        ),
        (
            _hand_urdf(arm_axis="1 0 0"),
            r"joint 'motor' \(the arm: it carries 'swing'\) turns about \(1, 0, 0\), 90.0 deg from the vertical",
        ),
    ],
)
def test_bad_urdf_raises_one_line_error(tmp_path, capfd, xml, pattern):
    """Bad structure, values or physics raise one URDFError line naming file, link/joint and the expected form.

    Nothing else reaches stderr (urdfdom's own messages are never triggered), and the file is unchanged.
    """
    path = tmp_path / "bad.urdf"
    path.write_text(xml)
    with pytest.raises(URDFError, match=pattern) as info:
        load_description(path)
    message = str(info.value)
    assert isinstance(info.value, ValueError)
    assert message.startswith(f"{path}: ") and "\n" not in message
    assert capfd.readouterr().err == ""
    assert path.read_text() == xml


def test_massless_moving_links_with_mass_in_fixed_children_load():
    """All of the pendulum's mass in a fixed child: the loader merges it, and M22 = m l^2 + J exactly."""
    bob = _FIXED_BOB.format(mass="0.05", inertia='ixx="2e-5" iyy="2e-5" izz="1e-6" ixy="0" ixz="0" iyz="0"')
    xml = _hand_urdf(
        pend_axis="1 0 0",
        pend_mass="0",
        pend_inertia='ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"',
        extra_joint=bob,
    )
    model = FurutaModel(load_description(xml=xml))
    assert (
        model.conventions.pendulum_offset == math.pi
    )  # the bob hangs 0.2 m below the pivot at the file's zero
    assert model.mass_matrix(np.zeros(2))[1, 1] == pytest.approx(0.05 * 0.2**2 + 2e-5, rel=1e-14)


def test_namespaced_urdf_loads_like_the_plain_one():
    """A default XML namespace (<robot xmlns=...>, as Drake writes) loads, with the same dynamics."""
    plain = _hand_urdf(pend_axis="1 0 0")
    spaced = plain.replace(
        '<robot name="home_build">', '<robot name="home_build" xmlns="http://drake.mit.edu">'
    )
    a, b = FurutaModel(load_description(xml=plain)), FurutaModel(load_description(xml=spaced))
    q, v, u = np.array([0.3, -1.0]), np.array([2.0, 1.0]), np.array([0.1, 0.0])
    np.testing.assert_array_equal(a.aba(q, v, u), b.aba(q, v, u))
    assert (b.torque_limit, b.conventions.arm_joint) == (1.0, "motor")
    # an element of another namespace (Drake's extensions) is not a URDF joint
    drake = spaced.replace(
        'xmlns="http://drake.mit.edu">',
        'xmlns="http://drake.mit.edu" xmlns:drake="http://drake.mit.edu/ext">',
    )
    drake = drake.replace("</robot>", '<drake:joint name="extra" type="planar"/></robot>')
    np.testing.assert_array_equal(FurutaModel(load_description(xml=drake)).aba(q, v, u), a.aba(q, v, u))


def test_declared_effort_damping_friction_are_read():
    """<limit effort> of the arm and <dynamics> of both joints become torque_limit, joint_damping, joint_friction."""
    xml = (
        _hand_urdf(pend_axis="1 0 0")
        .replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 1"/><dynamics damping="0.002" friction="0.01"/>')
        .replace('<axis xyz="1 0 0"/>', '<axis xyz="1 0 0"/><dynamics damping="3e-5"/>')
    )
    model = FurutaModel(load_description(xml=xml.replace('effort="1"', 'effort="0.25"', 1)))
    assert model.torque_limit == 0.25
    assert model.joint_damping == (0.002, 3e-5)
    assert model.joint_friction == (0.01, 0.0)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_decide_the_identity_and_carry_the_rigs_declarations(name):
    """A preset's URDF is already in the package convention; torque limit and damping are the rig's."""
    model, rig = load_model(name), PRESETS[name]
    c = model.conventions
    assert (c.arm_sign, c.pendulum_sign, c.pendulum_offset) == (1, 1, 0.0) and c.identity
    assert model.torque_limit == rig.torque_limit
    assert model.joint_damping == (0.0, rig.pend_damping) and model.joint_friction == (0.0, 0.0)
    assert c.m12_upright == pytest.approx(rig.pend_mass * rig.pend_com * rig.arm_length, rel=1e-12)
    d = c.as_dict()
    assert d["gravity"] == [0.0, 0.0, -rig.g] and len(c.sentences()) == 5


def test_missing_and_malformed_files(tmp_path):
    """A missing file, a directory, an oversized file and malformed XML give clear URDFErrors."""
    with pytest.raises(URDFError, match="not found"):
        load_description(tmp_path / "nope.urdf")
    with pytest.raises(URDFError, match="not a regular file"):
        load_description(tmp_path)
    huge = tmp_path / "huge.urdf"
    with huge.open("wb") as fh:
        fh.truncate(16 * 2**20 + 1)
    with pytest.raises(URDFError, match=r"huge.urdf: 16777217 bytes is more than a URDF's limit"):
        load_description(huge)
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link")
    with pytest.raises(URDFError, match=r"bad.urdf: not well-formed XML"):
        load_description(bad)


def test_description_cli_prints_and_rejects(tmp_path, capsys):
    """The description CLI prints a preset and exits 2 on an unknown rig."""
    from furuta_pin.description.__main__ import main

    assert main(["--rig", "kasahara"]) == 0
    assert capsys.readouterr().out == write_urdf(PRESETS["kasahara"])
    assert main(["--rig", "nope"]) == 2
    assert main(["--write-presets", str(tmp_path)]) == 0
    assert (tmp_path / "acosta.urdf").read_text() == write_urdf(PRESETS["acosta"])
    assert main(["--write-presets", str(tmp_path / "missing")]) == 2


def test_load_model_unknown_name_is_rig_error():
    """load_model with an unknown preset name (not a file) lists the valid names."""
    from furuta_pin import RigError

    with pytest.raises(RigError, match="hernandez_guzman"):
        load_model("not_a_rig")
    assert Path(preset_urdf_path("acosta")).is_file()


def test_single_joint_urdf_rejected():
    """A URDF with one movable joint is not a Furuta rig."""
    xml = _hand_urdf().split('<joint name="swing"')[0] + "</robot>"
    with pytest.raises(URDFError, match="found 1"):
        load_description(xml=xml)


def test_models_doc_loader_example_runs():
    """The python block of docs/models.md's loader section runs from the repository root and prints the decisions."""
    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "models.md").read_text(encoding="utf-8")
    section = text.split("## Your own rig: what the loader decides", 1)[1].split("\n## ", 1)[0]
    blocks = section.split("```python\n")[1:]
    assert len(blocks) == 1
    code = blocks[0].split("```", 1)[0]
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    assert lines[0] == f"1 -1 {math.pi} 10.0"
    assert len(lines) == 6 and lines[1].startswith("arm = joint 'Revolute_1'")


def test_gravity_for_a_preset_is_refused_not_ignored():
    """load_model refuses gravity or pendulum_zero for a preset (they would be silently unused)."""
    with pytest.raises(URDFError, match="gravity and pendulum_zero apply to a URDF file"):
        load_model("acosta", gravity=(0.0, -9.81, 0.0))
    with pytest.raises(URDFError, match="gravity and pendulum_zero apply to a URDF file"):
        load_model(PRESETS["kasahara"], pendulum_zero="hanging")


def test_declared_zero_is_checked_against_gravity():
    """pendulum_zero='upright' on a file whose zero hangs is refused, naming the joint and the height."""
    with pytest.raises(
        URDFError, match=r"declared upright, but at the zero of 'swing' its centre of mass is 0.1 m below"
    ):
        load_description(xml=_hand_urdf(), pendulum_zero="upright")
    with pytest.raises(URDFError, match=r"declared hanging, but .* 0.1 m above the pivot"):
        load_description(xml=_hand_urdf(pend_com_z=0.1), pendulum_zero="hanging")
    assert load_description(xml=_hand_urdf(pend_com_z=0.1), pendulum_zero="upright").pendulum_offset == 0.0
