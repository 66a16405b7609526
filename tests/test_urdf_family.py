"""The loader on a family of 60 generated Furuta URDFs (tests/urdf_family.py): conventions, declarations, dynamics."""

from __future__ import annotations

import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from urdf_family import furuta_urdf, raw_configuration, reference_gravity, reference_mass_matrix  # noqa: E402

from furuta_pin import URDFError  # noqa: E402
from furuta_pin.model.dynamics import FurutaModel  # noqa: E402

SEEDS = range(60)
_CACHE: dict[int, tuple[str, dict, FurutaModel]] = {}


def _family(seed: int) -> tuple[str, dict, FurutaModel]:
    if seed not in _CACHE:
        xml, truth = furuta_urdf(seed)
        gravity = truth["gravity"] if truth["gravity_declared"] else None
        _CACHE[seed] = (xml, truth, FurutaModel.from_urdf_text(xml, gravity=gravity))
    return _CACHE[seed]


def _file_model(xml: str, gravity: tuple[float, float, float]) -> pin.Model:
    """Pinocchio on the raw file, built here independently of the loader."""
    model = pin.buildModelFromXML(xml)
    model.gravity = pin.Motion(np.array(gravity), np.zeros(3))
    return model


def _file_q(model: pin.Model, names: tuple[str, str], angles: tuple[float, float]) -> np.ndarray:
    q = pin.neutral(model)
    for name, a in zip(names, angles):
        j = model.joints[model.getJointId(name)]
        if j.nq == 2:
            q[j.idx_q], q[j.idx_q + 1] = math.cos(a), math.sin(a)
        else:
            q[j.idx_q] = a
    return q


def _wrapped(a: float) -> float:
    return math.remainder(a, 2 * math.pi)


@pytest.mark.parametrize("seed", SEEDS)
def test_loader_decides_the_generators_conventions(seed):
    """Arm/pendulum roles, both signs and the zero offset equal the generator's truth (offset to 1e-9 rad)."""
    _, truth, model = _family(seed)
    c = model.conventions
    assert (c.arm_joint, c.pendulum_joint) == (truth["arm_joint"], truth["pendulum_joint"])
    assert (c.arm_sign, c.pendulum_sign) == (truth["arm_sign"], truth["pendulum_sign"])
    assert abs(_wrapped(c.pendulum_offset - truth["pendulum_offset"])) < 1e-9
    assert c.m12_upright > 0.0
    np.testing.assert_allclose(c.gravity, truth["gravity"], rtol=0, atol=1e-15)


@pytest.mark.parametrize("seed", SEEDS)
def test_loader_reads_declared_limits_damping_friction(seed):
    """torque_limit, joint_damping and joint_friction are the file's <limit effort> and <dynamics>, exactly."""
    _, truth, model = _family(seed)
    assert model.torque_limit == truth["torque_limit"]
    assert model.joint_damping == truth["joint_damping"]
    assert model.joint_friction == truth["joint_friction"]


@pytest.mark.parametrize("seed", SEEDS)
def test_model_equals_pinocchio_on_the_raw_file_up_to_the_declared_maps(seed):
    """M, g and ABA of the loader equal raw Pinocchio's through q_file = (s_a q_a, s_p q_p + off), to 1e-12."""
    xml, truth, model = _family(seed)
    raw = _file_model(xml, truth["gravity"])
    data = raw.createData()
    names = (truth["arm_joint"], truth["pendulum_joint"])
    order = [raw.joints[raw.getJointId(n)].idx_v for n in names]
    S = np.diag([float(model.conventions.arm_sign), float(model.conventions.pendulum_sign)])
    rng = np.random.default_rng(1000 + seed)
    for _ in range(8):
        q, v, tau = rng.uniform(-4, 4, 2), rng.uniform(-20, 20, 2), rng.uniform(-1, 1, 2)
        qf = _file_q(raw, names, model.conventions.to_file(q[0], q[1]))
        M_raw = pin.crba(raw, data, qf)[np.ix_(order, order)]
        g_raw = pin.computeGeneralizedGravity(raw, data, qf)[order]
        tau_f, v_f = np.zeros(2), np.zeros(2)
        tau_f[order], v_f[order] = S @ tau, S @ v
        acc_raw = pin.aba(raw, data, qf, v_f, tau_f)[order]
        M, g, acc = model.mass_matrix(q), model.gravity(q), model.aba(q, v, tau)
        scale_m = np.abs(M_raw).max()
        assert np.abs(M - S @ M_raw @ S).max() <= 1e-12 * scale_m
        assert np.abs(g - S @ g_raw).max() <= 1e-12 * (np.abs(g_raw).max() + scale_m)
        assert np.abs(acc - S @ acc_raw).max() <= 1e-12 * (np.abs(acc_raw).max() + 1.0)
        # the truth's own maps give the same configuration (to the offset's 1e-9)
        qt = _file_q(raw, names, raw_configuration(truth, q))
        assert np.abs(qt - qf).max() < 1e-9


@pytest.mark.parametrize("seed", SEEDS)
def test_model_equals_the_independent_rigid_body_reference(seed):
    """M(q) and g(q) equal the generator's own energy-based reference (no Pinocchio) to 1e-9 relative."""
    _, truth, model = _family(seed)
    rng = np.random.default_rng(2000 + seed)
    for q in rng.uniform(-4, 4, (6, 2)):
        M_ref, g_ref = reference_mass_matrix(truth, q), reference_gravity(truth, q)
        scale = np.abs(M_ref).max()
        assert np.abs(model.mass_matrix(q) - M_ref).max() <= 1e-9 * scale
        g_scale = truth["params"]["m1"] * 9.81 * (truth["params"]["l1"] + truth["params"]["L0"])
        assert np.abs(model.gravity(q) - g_ref).max() <= 1e-9 * g_scale
    # upright is an equilibrium of the pendulum, and the package's upright zero is the potential's maximum
    assert abs(model.gravity(np.zeros(2))[1]) <= 1e-9 * truth["params"]["m1"] * 9.81 * truth["params"]["l1"]
    assert model.potential_energy(np.array([0.0, 0.4])) < 0.0
    # M12 > 0 at upright: a positive theta_pend tilts towards the arm's positive rotation
    assert model.mass_matrix(np.zeros(2))[0, 1] > 0.0


def test_family_covers_every_feature():
    """The 60 seeds cover each generator option at least once (axes, signs, zeros, names, links, gravity...)."""
    counts: Counter[tuple[str, object]] = Counter()
    for seed in SEEDS:
        xml, truth, _ = _family(seed)
        for key, value in truth["options"].items():
            counts[(key, value if key != "arm_tilt_deg" else value > 0)] += 1
        counts[("limit", math.isfinite(truth["torque_limit"]))] += 1
        counts[("damping", truth["joint_damping"] != (0.0, 0.0))] += 1
        counts[("revolute", 'type="revolute"' in xml)] += 1
        counts[("massless_zero", '<mass value="0"/>' in xml)] += 1
    required = [
        ("world", "z_up"), ("world", "y_up"), ("world", "any_up"), ("arm_tilt_deg", True),
        ("arm_sign", -1), ("arm_sign", 1), ("pendulum_sign", -1), ("pendulum_sign", 1),
        ("pendulum_zero", "upright"), ("pendulum_zero", "hanging"), ("pendulum_zero", "other"),
        ("names", "misleading"), ("names", "parent_named"), ("names", "random"), ("names", "plain"),
        ("world_link", True), ("world_link", False), ("frames", "identity"), ("frames", "axes"),
        ("frames", "random"), ("pivot_on_fixed_child", True), ("meshes", True), ("shuffled", True),
        ("namespaced", True), ("limit", True), ("limit", False), ("damping", True), ("damping", False),
        ("revolute", True), ("massless_zero", True), ("revolute_without_range", True),
    ]  # fmt: skip
    missing = [r for r in required if counts[r] == 0]
    assert not missing, f"the family misses {missing}"
    masses = [furuta_urdf(s)[1]["params"]["m1"] for s in SEEDS]
    lengths = [furuta_urdf(s)[1]["params"]["L0"] for s in SEEDS]
    assert min(masses) < 0.02 and max(masses) > 3.0
    assert min(lengths) < 0.06 and max(lengths) > 1.0


def test_y_up_file_without_its_gravity_is_refused():
    """A Y-up file loaded under the default -z gravity is refused: its arm axis is horizontal."""
    seed = next(s for s in SEEDS if furuta_urdf(s)[1]["options"]["world"] == "y_up")
    xml, truth = furuta_urdf(seed)
    with pytest.raises(URDFError, match=r"deg from the vertical.*give its gravity vector") as info:
        FurutaModel.from_urdf_text(xml)
    assert "\n" not in str(info.value) and truth["arm_joint"] in str(info.value)


# ----------------------------------------------------------------- public URDFs (tests/data/public_urdfs)
PUBLIC = Path(__file__).parent / "data" / "public_urdfs"


def _check_against_file(model: FurutaModel, xml: str, gravity: tuple[float, float, float]) -> None:
    """The loader's M, g, ABA equal raw Pinocchio's on ``xml`` through the declared maps, to 1e-12."""
    raw = _file_model(xml, gravity)
    data = raw.createData()
    c = model.conventions
    names = (c.arm_joint, c.pendulum_joint)
    order = [raw.joints[raw.getJointId(n)].idx_v for n in names]
    S = np.diag([float(c.arm_sign), float(c.pendulum_sign)])
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, v, tau = rng.uniform(-4, 4, 2), rng.uniform(-20, 20, 2), rng.uniform(-0.1, 0.1, 2)
        qf = _file_q(raw, names, c.to_file(q[0], q[1]))
        M_raw = pin.crba(raw, data, qf)[np.ix_(order, order)]
        g_raw = pin.computeGeneralizedGravity(raw, data, qf)[order]
        v_f, tau_f = np.zeros(2), np.zeros(2)
        v_f[order], tau_f[order] = S @ v, S @ tau
        acc_raw = pin.aba(raw, data, qf, v_f, tau_f)[order]
        scale = np.abs(M_raw).max()
        assert np.abs(model.mass_matrix(q) - S @ M_raw @ S).max() <= 1e-12 * scale
        assert np.abs(model.gravity(q) - S @ g_raw).max() <= 1e-12 * (np.abs(g_raw).max() + scale)
        assert np.abs(model.aba(q, v, tau) - S @ acc_raw).max() <= 1e-12 * (np.abs(acc_raw).max() + 1.0)
    assert model.mass_matrix(np.zeros(2))[0, 1] > 0.0 and model.potential_energy(np.array([0.0, 0.3])) < 0.0


def test_public_qube_servo2_loads_with_its_sign_and_zero_decided():
    """vohongquann's QUBE-Servo 2 (axis -1 0 0, hanging zero): pendulum sign -1, offset pi, effort 10 N m."""
    path = PUBLIC / "vohongquann_qube_servo2.urdf"
    model = FurutaModel.from_urdf(path)
    c = model.conventions
    assert (c.arm_joint, c.pendulum_joint) == ("Revolute_1", "Revolute_2")
    assert (c.arm_sign, c.pendulum_sign, c.pendulum_offset) == (1, -1, math.pi)
    assert (model.torque_limit, model.joint_damping, model.joint_friction) == (10.0, (0.0, 0.0), (0.0, 0.0))
    _check_against_file(model, path.read_text(), c.gravity)


def test_public_y_up_file_needs_its_gravity():
    """PeriniLab's Y-up file is refused under -z gravity and loads under (0, -9.81, 0), upright off 0 and pi."""
    path = PUBLIC / "perinilab_rotary_pendulum.urdf"
    with pytest.raises(
        URDFError, match=r"'Revolute_3' .*90.0 deg from the vertical.*give its gravity vector"
    ):
        FurutaModel.from_urdf(path)
    model = FurutaModel.from_urdf(path, gravity=(0.0, -9.81, 0.0))
    c = model.conventions
    assert (c.arm_joint, c.pendulum_joint, c.arm_sign) == ("Revolute_3", "Revolute_5", 1)
    assert 0.2 < abs(abs(c.pendulum_offset) - math.pi) < 0.3  # "roughly hanging, ~0.26 rad away" (SOURCES.md)
    assert abs(model.gravity(np.zeros(2))[1]) < 1e-12  # the decided upright is the pendulum's equilibrium
    _check_against_file(model, path.read_text(), (0.0, -9.81, 0.0))


@pytest.mark.parametrize(
    "name, pattern, fix",
    [
        (
            "mika412_model.urdf",
            r"joint 'base_to_arm' is revolute without <limit>: add a <limit lower upper effort velocity> or make it continuous",
            ('<joint name="base_to_arm" type="revolute">', '<joint name="base_to_arm" type="continuous">'),
        ),
        (
            "rravenel_moment_furuta.urdf",
            r"joint 'pillar_to_arm' is revolute without <limit>",
            ('name="pillar_to_arm" type="revolute"', 'name="pillar_to_arm" type="continuous"'),
        ),
        (
            "rravenel_furuta.urdf",
            r"found 3: .*'arm_to_axle' and 'axle_to_rod' turn about the same line, so M is singular",
            ('name="arm_to_axle" type="continuous"', 'name="arm_to_axle" type="fixed"'),
        ),
    ],
)
def test_public_invalid_files_are_refused_and_the_stated_fix_loads(name, pattern, fix, capfd):
    """Each refused fixture gets one line naming file and joint; the fix it states loads and matches Pinocchio."""
    path = PUBLIC / name
    before = path.read_bytes()
    with pytest.raises(URDFError, match=pattern) as info:
        FurutaModel.from_urdf(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)
    assert capfd.readouterr().err == "" and path.read_bytes() == before
    text = path.read_text()
    assert fix[0] in text, fix[0]
    fixed = text.replace(fix[0], fix[1])
    model = FurutaModel.from_urdf_text(fixed)
    assert model.conventions.m12_upright > 0.0
    _check_against_file(model, fixed, model.conventions.gravity)
