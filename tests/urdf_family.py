"""A family of random, physically valid Furuta URDFs with their ground truth, for the loader tests.

:func:`furuta_urdf` turns a seed into the text of a two-joint Furuta URDF and the truth the
loader must find in it. The rig is first drawn in the package convention, in world
coordinates (state ``x = (theta_arm, theta_pend, ...)``, ``theta_pend = 0`` upright, a positive
``theta_pend`` tilting the pendulum towards the arm's positive rotation, the arm turning
counter-clockwise seen from above), then written the way other people write URDFs:

* axes along ``+-x``, ``+-y``, ``+-z`` or tilted, in link frames rotated at random (the
  world axes stay vertical and radial), or the whole arm axis tilted ~1 deg off vertical;
* the file's positive joint rotations opposite to the package's (``arm_sign``,
  ``pendulum_sign`` = -1) and its pendulum zero hanging, upright or anywhere;
* any joint and link names, including misleading ones (the pendulum joint called
  ``arm_joint``) and joints named after their parent links;
* links and joints listed in any order; a ``world`` link; extra fixed links, with and
  without mass; the moving links' mass partly or wholly in fixed children;
* masses 5 g to 10 kg, lengths 3 cm to 2 m; point masses and full tensors;
* with and without ``<limit effort>``, ``<dynamics damping friction>``, ``revolute`` (with or
  without a range) or ``continuous`` joints, mesh references that do not exist, a default XML
  namespace;
* a world that is Y-up or tilted, where the gravity vector must be given to the loader.

Torque limits and friction are tied to the rig's own units, so that the family tests catching
and not only refusing. With ``N`` the rig's natural torque (``(M11 - M12^2/M22) m1 g l1 / M12``,
:attr:`controllers.scales.RigScales.natural_torque`, computed here from the drawn bodies), the
arm joint's ``<limit effort>`` is a multiple of the run's refusal threshold
``T = max(1.5 N, R / 0.6)`` (``R = (M12/M22) m1 g l1``, the pendulum's largest reaction on the
arm; :func:`furuta_pin.sim.scenario.required_torque`), drawn from a stream of its own
(``default_rng([seed, 11])``):

* ``"feasible"`` (14 in 20): ``k T + tau_c,arm`` with ``k`` uniform in [4/3, 20/3] (2 to 10
  natural torques where ``1.5 N`` decides) and ``tau_c,arm`` the arm's declared Coulomb
  friction, which the threshold adds: feasible by construction;
* ``"none"`` (3 in 20): no effort (the arm joint is then ``continuous``);
* ``"infeasible"`` (3 in 20): ``k T + tau_c,arm`` with ``k`` uniform in [0.15, 0.8], below the
  threshold: the run must refuse them, naming the torque it would need.

``truth["options"]`` records ``limit_class`` and ``limit_factor``. Declared friction is a
fraction of the same units: arm Coulomb ``[1e-3, 0.2] N``, arm damping ``[1e-4, 0.05] N / w0``,
pendulum Coulomb ``[1e-5, 2e-3] m1 g l1``, pendulum damping ``[1e-4, 5e-3] 2 M22 w0`` (a damping
ratio), ``w0 = sqrt(m1 g l1 / M22)``.

The truth is independent of Pinocchio: :func:`reference_mass_matrix` and
:func:`reference_gravity` evaluate the rigid-body kinetic and potential energies of the
drawn bodies directly (``v_b = thd_arm u x (c - p_arm) + thd_pend w x (c - p_pivot)``,
``omega_b = thd_arm u + thd_pend w``), so a loader that decides a sign or an offset wrongly
disagrees with them.

Use::

    xml, truth = furuta_urdf(7)
    model = FurutaModel.from_urdf_text(xml, gravity=truth["gravity"])  # or write it to a file
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["furuta_urdf", "raw_configuration", "reference_gravity", "reference_mass_matrix"]

_SYLLABLES = ("ka", "lo", "mi", "ne", "ru", "ta", "vo", "xi", "ze", "qu", "pa", "so")


# ----------------------------------------------------------------- geometry helpers
def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _axis_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation that maps coordinate axes onto coordinate axes (signed permutation, det +1)."""
    while True:
        perm = rng.permutation(3)
        signs = rng.choice([-1.0, 1.0], size=3)
        R = np.zeros((3, 3))
        R[np.arange(3), perm] = signs
        if np.linalg.det(R) > 0:
            return R


def _frame_rotation(rng: np.random.Generator, style: str) -> np.ndarray:
    if style == "identity":
        return np.eye(3)
    if style == "axes":
        return _axis_rotation(rng)
    return _random_rotation(rng)


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-9:  # gimbal lock (pitch = +-pi/2): put the turn in yaw
        return 0.0, math.copysign(math.pi / 2, -R[2, 0]), math.atan2(-R[0, 1], R[1, 1])
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return (
        _rot(np.array([0, 0, 1.0]), yaw)
        @ _rot(np.array([0, 1.0, 0]), pitch)
        @ _rot(np.array([1.0, 0, 0]), roll)
    )


def _f(x: float) -> str:
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def _v(xs: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(_f(x) for x in xs)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _box_inertia(rng: np.random.Generator, mass: float, size: float, kind: str) -> np.ndarray:
    """Principal moments of a body of ``mass`` and characteristic ``size`` (diagonal, COM frame)."""
    if kind == "point":
        return np.zeros((3, 3))
    if kind == "rod":  # slender along local z
        r = rng.uniform(0.005, 0.08) * size
        return np.diag(
            [mass * (3 * r * r + size * size) / 12, mass * (3 * r * r + size * size) / 12, mass * r * r / 2]
        )
    a, b, c = (rng.uniform(0.05, 1.0) * size for _ in range(3))
    return np.diag([mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12])


class _Body:
    """A rigid body at the package's zero configuration, world coordinates."""

    def __init__(self, group: str, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
        self.group = group  # "base", "arm" or "pend"
        self.mass = mass
        self.com = np.asarray(com, float)
        self.inertia = np.asarray(inertia, float)  # at the COM, world axes


def _name_maker(rng: np.random.Generator):
    used: set[str] = set()

    def make(hint: str, style: str) -> str:
        while True:
            if style == "plain":
                base = hint
            else:
                base = "".join(rng.choice(_SYLLABLES, size=int(rng.integers(2, 4))))
                base += "_" + str(int(rng.integers(0, 100)))
            name = base
            k = 1
            while name in used:
                name = f"{base}_{k}"
                k += 1
            used.add(name)
            return name

    return make


# ----------------------------------------------------------------- the generator
def furuta_urdf(seed: int) -> tuple[str, dict[str, Any]]:
    """A random, physically valid Furuta URDF and its ground truth.

    Args:
        seed: the seed of :func:`numpy.random.default_rng`; the same seed gives the same bytes.

    Returns:
        ``(xml, truth)``. ``truth`` holds:

        * ``arm_joint``, ``pendulum_joint``: the joint names the loader must pick;
        * ``arm_sign``, ``pendulum_sign`` (+-1) and ``pendulum_offset`` [rad] in (-pi, pi]: the
          file's angles are ``q_arm = arm_sign theta_arm`` and
          ``q_pend = pendulum_sign theta_pend + pendulum_offset``;
        * ``pendulum_zero``: ``"upright"``, ``"hanging"`` or ``"other"`` (the file's zero);
        * ``gravity``: the world's gravity vector [m/s^2]; ``gravity_declared``: True when it is
          not Pinocchio's default ``(0, 0, -9.81)`` and must be given to the loader;
        * ``torque_limit`` [N m] (``math.inf`` when the arm joint declares no effort),
          ``scales``: ``natural_torque``, ``reaction`` and ``required_torque`` [N m] (the run's
          refusal threshold, see the module docstring), from the drawn bodies;
          ``joint_damping`` [N m s/rad] and ``joint_friction`` [N m] as (arm, pendulum);
        * ``params``: ``m1`` [kg] (pendulum, fixed children included), ``l1`` [m] (pivot to its
          centre of mass), ``L0`` [m] (arm axis to pivot), ``J_pivot`` [kg m^2] (pendulum about
          its pivot axis), ``I0`` [kg m^2] (arm, pendulum excluded, about the arm axis);
        * ``geometry``: the bodies and axes at the package's zero, for :func:`reference_mass_matrix`
          and :func:`reference_gravity`;
        * ``options``: the features drawn for this seed (for messages and coverage counts).
    """
    rng = np.random.default_rng(seed)
    opts: dict[str, Any] = {"revolute_without_range": False}

    # --- the world
    world = rng.choice(["z_up", "z_up", "z_up", "z_up", "y_up", "any_up"])
    opts["world"] = str(world)
    if world == "z_up":
        up = np.array([0.0, 0.0, 1.0])
        g = 9.81
    elif world == "y_up":
        up = np.array([0.0, 1.0, 0.0])
        g = float(rng.uniform(9.78, 9.83))
    else:
        up = rng.normal(size=3)
        up /= np.linalg.norm(up)
        g = float(rng.uniform(9.78, 9.83))
    gravity = -g * up
    gravity_declared = world != "z_up"
    tilt = float(rng.choice([0.0, 0.0, 0.0, 0.0, 0.0, float(rng.uniform(0.2, 1.5))]))
    opts["arm_tilt_deg"] = tilt

    # --- the rig in the package convention (world coordinates, package zero)
    for _attempt in range(100):
        horiz = np.cross(up, rng.normal(size=3))
        horiz /= np.linalg.norm(horiz)
        u = _rot(horiz, math.radians(tilt)) @ up  # the arm's positive rotation axis
        e1 = np.cross(u, rng.normal(size=3))
        e1 /= np.linalg.norm(e1)  # the arm's direction at theta_arm = 0
        e2 = np.cross(u, e1)  # the direction of the arm's positive rotation at the pivot
        w = -e1  # the pendulum's positive rotation axis: from the pivot towards the motor axis
        d = up - (up @ w) * w
        d /= np.linalg.norm(d)  # upright: the centre of mass as high as it can be at theta_arm = 0

        L0 = _log_uniform(rng, 0.03, 2.0)
        Lp = _log_uniform(rng, 0.03, 2.0)
        l1 = float(rng.uniform(0.3, 0.9)) * Lp
        m_arm = _log_uniform(rng, 0.005, 10.0)
        m_pend = _log_uniform(rng, 0.005, 10.0)
        height = float(rng.uniform(0.02, 0.5))
        p_arm = rng.uniform(-0.2, 0.2, size=3) + height * u  # a point of the arm axis
        pivot = p_arm + L0 * e1 + float(rng.uniform(-0.2, 0.2)) * L0 * u
        along = float(rng.choice([0.0, 0.0, float(rng.uniform(-0.5, 0.5))])) * L0  # COM along the pivot axis

        bodies: list[_Body] = []
        # pendulum: a rod, maybe a bob in a fixed child, maybe everything in fixed children
        pend_split = str(rng.choice(["link", "link", "split", "children"]))
        kinds = ["rod", "box", "point"]
        frac = (
            1.0
            if pend_split == "link"
            else (0.0 if pend_split == "children" else float(rng.uniform(0.2, 0.8)))
        )
        rod_c = pivot + l1 * d + along * w
        pend_parts: list[tuple[str, float, np.ndarray, np.ndarray]] = []
        if frac > 0:
            pend_parts.append(
                ("link", m_pend * frac, rod_c, _box_inertia(rng, m_pend * frac, Lp, str(rng.choice(kinds))))
            )
        if frac < 1:
            n_child = int(rng.integers(1, 3))
            rest = m_pend * (1 - frac)
            for k in range(n_child):
                m = rest / n_child
                c = pivot + float(rng.uniform(0.3, 1.0)) * Lp * d + float(rng.uniform(-0.2, 0.2)) * L0 * w
                pend_parts.append((f"child{k}", m, c, _box_inertia(rng, m, 0.3 * Lp, str(rng.choice(kinds)))))
        for where, m, c, I_p in pend_parts:
            # principal axes: rod along d (local z -> d), turned about d at random; sometimes fully random
            Rb = np.column_stack((w, np.cross(d, w), d))
            Rb = Rb @ (_rot(np.array([0, 0, 1.0]), float(rng.uniform(-math.pi, math.pi))))
            if rng.random() < 0.25:
                Rb = _random_rotation(rng)
            bodies.append(_Body("pend:" + where, m, c, Rb @ I_p @ Rb.T))
        # arm: a bar along e1, maybe a hub or counterweight in fixed children
        arm_split = str(rng.choice(["link", "link", "split", "children"]))
        frac = (
            1.0 if arm_split == "link" else (0.0 if arm_split == "children" else float(rng.uniform(0.2, 0.8)))
        )
        arm_parts = []
        if frac > 0:
            arm_parts.append(("link", m_arm * frac, p_arm + float(rng.uniform(0.0, 0.7)) * L0 * e1, L0))
        if frac < 1:
            arm_parts.append(
                ("child0", m_arm * (1 - frac), p_arm + float(rng.uniform(-0.3, 0.5)) * L0 * e1, 0.5 * L0)
            )
        for where, m, c, size in arm_parts:
            I_a = _box_inertia(rng, m, size, str(rng.choice(["box", "rod", "box"])))
            Rb = np.column_stack((u, e2, e1)) if rng.random() < 0.7 else _random_rotation(rng)
            bodies.append(_Body("arm:" + where, m, c, Rb @ I_a @ Rb.T))
        # base: irrelevant to the dynamics, present or not
        if rng.random() < 0.7:
            mb = _log_uniform(rng, 0.05, 20.0)
            bodies.append(_Body("base:link", mb, p_arm - 0.5 * height * u, _box_inertia(rng, mb, 0.2, "box")))

        geometry = {
            "arm_axis": u,
            "arm_point": p_arm,
            "pend_axis": w,
            "pivot": pivot,
            "bodies": bodies,
            "gravity": gravity,
        }
        M0 = _mass_matrix(geometry, 0.0, 0.0)
        trans, rot = _m12_parts(geometry)
        # A Furuta pendulum: M positive definite and well conditioned, the coupling M12 carried by the
        # centre of mass (so that "tilts towards the arm's positive rotation" and "M12 > 0" agree).
        eig = np.linalg.eigvalsh(M0)
        if eig[0] > 1e-7 * eig[1] and trans > 0 and abs(rot) < 0.5 * trans:
            break
    else:  # pragma: no cover - the draw above succeeds within a few attempts
        raise RuntimeError(f"seed {seed}: no well-conditioned rig in 100 draws")

    # --- the rig's own units, for the torque limit and the friction (see "Torque limits" above)
    natural, mgl, m22, reaction = _natural_torque(geometry)
    w0 = math.sqrt(mgl / m22)
    need = max(1.5 * natural, reaction / 0.6)  # the run's refusal threshold, friction aside
    lim_rng = np.random.default_rng([seed, 11])  # its own stream: the rest of the draw stays as it was
    limit_class = str(lim_rng.choice(["feasible"] * 14 + ["none"] * 3 + ["infeasible"] * 3))
    limit_factor = float(
        lim_rng.uniform(4 / 3, 20 / 3) if limit_class == "feasible" else lim_rng.uniform(0.15, 0.8)
    )
    opts.update(limit_class=limit_class, limit_factor=limit_factor if limit_class != "none" else None)

    # --- the file's conventions
    arm_sign = int(rng.choice([-1, 1]))
    pend_sign = int(rng.choice([-1, 1]))
    zero = str(rng.choice(["upright", "hanging", "hanging", "other"]))
    theta0 = {"upright": 0.0, "hanging": math.pi, "other": float(rng.uniform(-math.pi, math.pi))}[zero]
    offset = math.remainder(-pend_sign * theta0, 2 * math.pi)
    if offset == -math.pi:
        offset = math.pi
    opts.update(arm_sign=arm_sign, pendulum_sign=pend_sign, pendulum_zero=zero)

    # --- the bodies at the file's zero (pendulum turned to theta0)
    R0 = _rot(w, theta0)
    at_file_zero: list[_Body] = []
    for b in bodies:
        if b.group.startswith("pend"):
            at_file_zero.append(_Body(b.group, b.mass, pivot + R0 @ (b.com - pivot), R0 @ b.inertia @ R0.T))
        else:
            at_file_zero.append(b)

    # --- names
    name_style = str(rng.choice(["random", "random", "misleading", "parent_named", "plain"]))
    opts["names"] = name_style
    make = _name_maker(rng)
    plain = name_style == "plain"
    has_world = bool(rng.random() < 0.4)
    opts["world_link"] = has_world
    ln = {
        "world": "world",
        "base": make("base_link", "plain" if plain else "random"),
        "arm": make("arm", "plain" if plain else "random"),
        "pend": make("pendulum", "plain" if plain else "random"),
    }
    if name_style == "misleading":
        ln["arm"], ln["pend"] = make("pendulum_link", "plain"), make("arm_link", "plain")
    jn_arm = make("arm_joint", "plain" if plain else "random")
    jn_pend = make("pendulum_joint", "plain" if plain else "random")
    if name_style == "misleading":
        jn_arm, jn_pend = make("pendulum_joint", "plain"), make("arm_joint", "plain")

    # --- frames at the file's zero (world poses of the link frames)
    frame_style = str(rng.choice(["identity", "axes", "axes", "random", "random"]))
    opts["frames"] = frame_style
    T_base = (np.eye(3), np.zeros(3))
    if has_world:
        T_base = (_frame_rotation(rng, frame_style), rng.uniform(-0.3, 0.3, size=3))
    R_aj = _frame_rotation(rng, frame_style)
    T_arm = (R_aj, p_arm + float(rng.uniform(-0.1, 0.1)) * u)
    mount = bool(rng.random() < 0.3)  # the pendulum joint hangs on a fixed child of the arm
    opts["pivot_on_fixed_child"] = mount
    R_pj = _frame_rotation(rng, frame_style)
    T_pend = (R_pj, pivot + float(rng.uniform(-0.05, 0.05)) * w)
    if name_style == "parent_named":  # as onshape exports: each joint carries its parent link's name
        jn_arm = ln["base"]
        jn_pend = ln["arm"]

    def rel(
        parent: tuple[np.ndarray, np.ndarray], child: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        Rp, pp = parent
        Rc, pc = child
        return Rp.T @ Rc, Rp.T @ (pc - pp)

    elements: list[str] = []
    meshes = bool(rng.random() < 0.25)
    opts["meshes"] = meshes

    def origin(R: np.ndarray, p: np.ndarray) -> str:
        assert np.abs(_rpy_matrix(*_rpy(R)) - R).max() < 1e-12, "rpy does not round-trip"
        return f'<origin xyz="{_v(p)}" rpy="{_v(_rpy(R))}"/>'

    def link(
        name: str, frame: tuple[np.ndarray, np.ndarray], body: _Body | None, massless: str = "none"
    ) -> str:
        parts = [f'  <link name="{name}">']
        if body is not None:
            R, p = frame
            R_in = _frame_rotation(rng, "random" if rng.random() < 0.5 else "identity")
            Rl = R.T @ body.com - R.T @ p
            I_local = (R @ R_in).T @ body.inertia @ (R @ R_in)
            parts += [
                "    <inertial>",
                f"      {origin(R_in, Rl)}",
                f'      <mass value="{_f(body.mass)}"/>',
                f'      <inertia ixx="{_f(I_local[0, 0])}" ixy="{_f(I_local[0, 1])}" ixz="{_f(I_local[0, 2])}" '
                f'iyy="{_f(I_local[1, 1])}" iyz="{_f(I_local[1, 2])}" izz="{_f(I_local[2, 2])}"/>',
                "    </inertial>",
            ]
        elif massless == "zero":
            parts += [
                "    <inertial>",
                '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                '      <mass value="0"/>',
                '      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
                "    </inertial>",
            ]
        if meshes:
            parts += [
                "    <visual>",
                '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                f'      <geometry><mesh filename="package://missing_pkg/meshes/{name}.stl" scale="0.001 0.001 0.001"/></geometry>',
                "    </visual>",
            ]
        parts.append("  </link>")
        return "\n".join(parts)

    def fixed_joint(name: str, parent: str, child: str, T: tuple[np.ndarray, np.ndarray]) -> str:
        return "\n".join(
            [
                f'  <joint name="{name}" type="fixed">',
                f'    <parent link="{parent}"/>',
                f'    <child link="{child}"/>',
                f"    {origin(*T)}",
                "  </joint>",
            ]
        )

    def body_of(group: str) -> _Body | None:
        return next((b for b in at_file_zero if b.group == group), None)

    def random_pose(near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _frame_rotation(rng, frame_style), near + rng.uniform(-0.05, 0.05, size=3)

    # root links
    if has_world:
        elements.append('  <link name="world"/>')
        elements.append(fixed_joint(make("world_joint", "random"), "world", ln["base"], T_base))
    elements.append(link(ln["base"], T_base, body_of("base:link")))
    # extra fixed links on the base, with and without mass
    if rng.random() < 0.5:
        name = make("sensor", "random")
        T = random_pose(p_arm)
        extra = _Body("base:extra", _log_uniform(rng, 0.01, 1.0), T[1], _box_inertia(rng, 0.1, 0.05, "box"))
        elements.append(link(name, T, extra if rng.random() < 0.5 else None))
        elements.append(fixed_joint(make("sensor_joint", "random"), ln["base"], name, rel(T_base, T)))

    # joints' common parts
    damping = [0.0, 0.0]
    friction = [0.0, 0.0]
    torque_limit = math.inf

    def movable(
        name: str, parent: str, child: str, T: tuple[np.ndarray, np.ndarray], axis: np.ndarray, k: int
    ) -> str:
        nonlocal torque_limit
        jtype = str(rng.choice(["continuous", "revolute"]))
        if k == 0 and limit_class == "none":
            jtype = "continuous"  # urdfdom needs an effort on a revolute joint
        lines = [
            f'  <joint name="{name}" type="{jtype}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f"    {origin(*T)}",
            f'    <axis xyz="{_v(axis)}"/>',
        ]
        effort = None
        if jtype == "revolute" or rng.random() < 0.5:
            effort = _log_uniform(rng, 0.01, 50.0)
        # the arm's friction first: the arm's limit covers its breakaway
        dyn_draw = rng.random() < 0.5
        if dyn_draw:
            damp_draw = bool(rng.random() < 0.7)
            if damp_draw:
                unit = natural / w0 if k == 0 else 2.0 * m22 * w0
                damping[k] = _log_uniform(rng, 1e-4, 0.05 if k == 0 else 0.005) * unit
            fric_draw = bool(rng.random() < 0.5)
            if fric_draw:
                friction[k] = _log_uniform(rng, 1e-3, 0.2) * (natural if k == 0 else 0.01 * mgl)
        if k == 0:
            effort = None if limit_class == "none" else limit_factor * need + friction[0]
        if (
            jtype == "revolute" and rng.random() < 0.2
        ):  # as onshape exports: no lower/upper (urdfdom reads 0, 0)
            opts["revolute_without_range"] = True
            lines.append(f'    <limit effort="{_f(effort)}" velocity="{_f(rng.uniform(5, 100))}"/>')
        elif jtype == "revolute":
            lo, hi = -float(rng.uniform(4.0, 30.0)), float(rng.uniform(4.0, 30.0))
            lines.append(
                f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" velocity="{_f(rng.uniform(5, 100))}"/>'
            )
        elif effort is not None:
            lines.append(f'    <limit effort="{_f(effort)}" velocity="{_f(rng.uniform(5, 100))}"/>')
        if k == 0 and effort is not None:
            torque_limit = effort
        if dyn_draw:
            attrs = []
            if damp_draw:
                attrs.append(f'damping="{_f(damping[k])}"')
            if fric_draw:
                attrs.append(f'friction="{_f(friction[k])}"')
            if attrs:
                lines.append(f"    <dynamics {' '.join(attrs)}/>")
        lines.append("  </joint>")
        return "\n".join(lines)

    # arm joint and arm link
    a_local = R_aj.T @ (arm_sign * u)
    elements.append(movable(jn_arm, ln["base"], ln["arm"], rel(T_base, T_arm), a_local, 0))
    arm_link_body = body_of("arm:link")
    elements.append(link(ln["arm"], T_arm, arm_link_body, massless=str(rng.choice(["none", "zero"]))))
    pend_parent, T_parent = ln["arm"], T_arm
    arm_child = body_of("arm:child0")
    if arm_child is not None or mount:
        name = make("arm_mount", "random" if not plain else "plain")
        T = random_pose(arm_child.com if arm_child is not None else pivot)
        elements.append(link(name, T, arm_child))
        elements.append(fixed_joint(make("arm_mount_joint", "random"), ln["arm"], name, rel(T_arm, T)))
        if mount:
            pend_parent, T_parent = name, T
    # pendulum joint and pendulum link
    p_local = R_pj.T @ (pend_sign * w)
    elements.append(movable(jn_pend, pend_parent, ln["pend"], rel(T_parent, T_pend), p_local, 1))
    elements.append(
        link(ln["pend"], T_pend, body_of("pend:link"), massless=str(rng.choice(["none", "zero"])))
    )
    for k in range(3):
        child = body_of(f"pend:child{k}")
        if child is None:
            continue
        name = make("bob", "random")
        T = random_pose(child.com)
        elements.append(link(name, T, child))
        elements.append(fixed_joint(make("bob_joint", "random"), ln["pend"], name, rel(T_pend, T)))
    if rng.random() < 0.5:  # a massless tip frame
        name = make("tip", "random")
        T = random_pose(pivot + Lp * (R0 @ d))
        elements.append(link(name, T, None))
        elements.append(fixed_joint(make("tip_joint", "random"), ln["pend"], name, rel(T_pend, T)))

    shuffled = bool(rng.random() < 0.6)
    opts["shuffled"] = shuffled
    if shuffled:
        elements = [elements[i] for i in rng.permutation(len(elements))]
    namespaced = bool(rng.random() < 0.15)
    opts["namespaced"] = namespaced
    ns = ' xmlns="http://drake.mit.edu"' if namespaced else ""
    xml = "\n".join(
        ['<?xml version="1.0"?>', f'<robot name="{make("robot", "random")}"{ns}>', *elements, "</robot>", ""]
    )

    pend = [b for b in bodies if b.group.startswith("pend")]
    arm = [b for b in bodies if b.group.startswith("arm")]
    m1 = sum(b.mass for b in pend)
    com = sum(b.mass * b.com for b in pend) / m1
    r = com - pivot
    l1 = float(np.linalg.norm(r - (r @ w) * w))
    J_pivot = sum(
        float(w @ b.inertia @ w) + b.mass * float(np.linalg.norm(np.cross(w, b.com - pivot)) ** 2)
        for b in pend
    )
    I0 = sum(
        float(u @ b.inertia @ u) + b.mass * float(np.linalg.norm(np.cross(u, b.com - p_arm)) ** 2)
        for b in arm
    )
    truth: dict[str, Any] = {
        "arm_joint": jn_arm,
        "pendulum_joint": jn_pend,
        "arm_sign": arm_sign,
        "pendulum_sign": pend_sign,
        "pendulum_offset": offset,
        "pendulum_zero": zero,
        "gravity": tuple(float(x) for x in gravity),
        "gravity_declared": gravity_declared,
        "torque_limit": torque_limit,
        "scales": {"natural_torque": natural, "reaction": reaction, "required_torque": need + friction[0]},
        "joint_damping": (damping[0], damping[1]),
        "joint_friction": (friction[0], friction[1]),
        "params": {
            "m1": m1,
            "l1": l1,
            "L0": float(np.linalg.norm(np.cross(u, pivot - p_arm))),
            "J_pivot": J_pivot,
            "I0": I0,
        },
        "geometry": geometry,
        "options": opts,
    }
    return xml, truth


# ----------------------------------------------------------------- the independent reference
def _posed(
    geometry: dict[str, Any], theta_arm: float, theta_pend: float
) -> tuple[list[_Body], np.ndarray, np.ndarray, np.ndarray]:
    """Bodies, pendulum axis, pivot and arm axis at the package state (theta_arm, theta_pend)."""
    u, pa = geometry["arm_axis"], geometry["arm_point"]
    w, pp = geometry["pend_axis"], geometry["pivot"]
    Rp = _rot(w, theta_pend)
    Ra = _rot(u, theta_arm)
    out = []
    for b in geometry["bodies"]:
        c, I = b.com, b.inertia
        if b.group.startswith("pend"):
            c, I = pp + Rp @ (c - pp), Rp @ I @ Rp.T
        if not b.group.startswith("base"):
            c, I = pa + Ra @ (c - pa), Ra @ I @ Ra.T
        out.append(_Body(b.group, b.mass, c, I))
    return out, Ra @ w, pa + Ra @ (pp - pa), u


def _mass_matrix(geometry: dict[str, Any], theta_arm: float, theta_pend: float) -> np.ndarray:
    bodies, w, pp, u = _posed(geometry, theta_arm, theta_pend)
    pa = geometry["arm_point"]
    M = np.zeros((2, 2))
    for b in bodies:
        if b.group.startswith("base"):
            continue
        cols = [(u, np.cross(u, b.com - pa))]
        if b.group.startswith("pend"):
            cols.append((w, np.cross(w, b.com - pp)))
        for i, (oi, vi) in enumerate(cols):
            for j, (oj, vj) in enumerate(cols):
                M[i, j] += float(oi @ b.inertia @ oj) + b.mass * float(vi @ vj)
    return M


def _natural_torque(geometry: dict[str, Any]) -> tuple[float, float, float, float]:
    """``((M11_down - M12^2/M22) mgl / M12, mgl, M22, (M12/M22) mgl)`` [N m, N m, kg m^2, N m].

    The same definition as :attr:`controllers.scales.RigScales.natural_torque` (``M12``, ``M22``
    at the upright, ``M11`` hanging, ``mgl`` half the potential drop), evaluated without Pinocchio.
    """
    up = _mass_matrix(geometry, 0.0, 0.0)
    down = _mass_matrix(geometry, 0.0, math.pi)
    gvec = np.asarray(geometry["gravity"], float)

    def potential(theta_pend: float) -> float:
        bodies = _posed(geometry, 0.0, theta_pend)[0]
        return -sum(b.mass * float(gvec @ b.com) for b in bodies if b.group.startswith("pend"))

    mgl = 0.5 * (potential(0.0) - potential(math.pi))
    natural = (down[0, 0] - up[0, 1] ** 2 / up[1, 1]) * mgl / up[0, 1]
    return natural, mgl, float(up[1, 1]), up[0, 1] / up[1, 1] * mgl


def _m12_parts(geometry: dict[str, Any]) -> tuple[float, float]:
    """M12 at the package zero split into its centre-of-mass (translational) and rotational parts."""
    bodies, w, pp, u = _posed(geometry, 0.0, 0.0)
    pa = geometry["arm_point"]
    trans = rot = 0.0
    for b in bodies:
        if b.group.startswith("pend"):
            trans += b.mass * float(np.cross(u, b.com - pa) @ np.cross(w, b.com - pp))
            rot += float(u @ b.inertia @ w)
    return trans, rot


def reference_mass_matrix(truth: dict[str, Any], q: np.ndarray) -> np.ndarray:
    """M(q) [kg m^2] in the package convention, from the drawn bodies' kinetic energy (no Pinocchio)."""
    return _mass_matrix(truth["geometry"], float(q[0]), float(q[1]))


def reference_gravity(truth: dict[str, Any], q: np.ndarray) -> np.ndarray:
    """g(q) = dV/dq [N m] in the package convention, ``V = -sum m_b gravity . c_b`` (no Pinocchio)."""
    geometry = truth["geometry"]
    bodies, w, pp, u = _posed(geometry, float(q[0]), float(q[1]))
    pa = geometry["arm_point"]
    gvec = np.asarray(geometry["gravity"], float)
    out = np.zeros(2)
    for b in bodies:
        if b.group.startswith("base"):
            continue
        out[0] -= b.mass * float(gvec @ np.cross(u, b.com - pa))
        if b.group.startswith("pend"):
            out[1] -= b.mass * float(gvec @ np.cross(w, b.com - pp))
    return out


def raw_configuration(truth: dict[str, Any], q: np.ndarray) -> tuple[float, float]:
    """The file's joint angles ``(q_arm, q_pend)`` [rad] of the package angles ``q`` (the truth's maps)."""
    return (
        truth["arm_sign"] * float(q[0]),
        truth["pendulum_sign"] * float(q[1]) + truth["pendulum_offset"],
    )
