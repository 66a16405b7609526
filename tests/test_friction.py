"""Friction models: validation, the exact bristle update, stiff stability, static maps, dead zone."""

import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from furuta_pin import load_model
from furuta_pin.controllers.base import Controller
from furuta_pin.plant.friction import (
    ACOSTA_K,
    ArmFriction,
    CoulombViscous,
    DeadZone,
    LuGreParams,
    PendulumDamping,
    StribeckStatic,
    acosta_table2_inertia,
    acosta_table2_lugre,
)
from furuta_pin.sim.simulator import Plant, SimConfig, simulate


class _Const(Controller):
    name = "const"

    def __init__(self, u: float) -> None:
        self.u = u

    def __call__(self, t, x):
        return self.u


def _lugre(sigma0=222.0, sigma1=1.77):
    return LuGreParams(sigma0, sigma1, (0.0163, 0.0148), (1.656, 1.708), (2.930, 2.804), (0.93, 0.97))


def test_table2_conversion():
    """Table 2 (+) and (-) columns are multiplied by K = 7.4 N m/V."""
    p = acosta_table2_lugre()
    assert p.tau_c == pytest.approx((0.2238 * 7.4, 0.2308 * 7.4))
    assert p.tau_s == pytest.approx((0.3960 * 7.4, 0.3789 * 7.4))
    assert p.sigma0 == pytest.approx(30 * ACOSTA_K)
    assert acosta_table2_lugre(scale_sigmas=False).sigma0 == 30.0
    assert acosta_table2_inertia()[0] == pytest.approx(0.00222)


def test_sigma1_consistent_with_238():
    """Table 2's sigma1 follows from (2.38) with a damping ratio of about 1.2, in either unit system."""
    j = 0.00035  # mean of the (+) and (-) J_a [V s^2/rad]
    zeta = (0.2389 + 0.0021) / (2 * math.sqrt(30 * j))
    zeta_k = (0.2389 * 7.4 + 0.0021 * 7.4) / (2 * math.sqrt(30 * 7.4 * j * 7.4))
    assert zeta == pytest.approx(1.176, abs=1e-3)
    assert zeta_k == pytest.approx(zeta, rel=1e-12)


@pytest.mark.parametrize(
    "kwargs, text",
    [
        ({"sigma0": -1.0}, "sigma0"),
        ({"sigma1": -0.1}, "sigma1"),
        ({"tau_s": (1.0, 2.804)}, "tau_s (+)"),
        ({"v_s": 0.0}, "v_s"),
        ({"tau_c": (1.0, -1.0)}, "tau_c"),
        ({"sigma2": math.nan}, "sigma2"),
    ],
)
def test_lugre_rejects_bad_parameters(kwargs, text):
    """Negative, zero, non-finite or inconsistent LuGre parameters raise a ValueError naming the field."""
    base = dict(sigma0=222.0, sigma1=1.7, sigma2=0.016, tau_c=(1.656, 1.708), tau_s=(2.93, 2.804), v_s=0.93)
    base.update(kwargs)
    with pytest.raises(ValueError, match=re.escape(text)):
        LuGreParams(**base)


def test_stribeck_rejects_inconsistent():
    """A Stribeck map with tau_s < tau_c or v_s <= 0 raises a ValueError."""
    with pytest.raises(ValueError, match="tau_s"):
        StribeckStatic(tau_c=2.0, tau_s=1.0, v_s=1.0)
    with pytest.raises(ValueError, match="v_s"):
        StribeckStatic(tau_c=1.0, tau_s=2.0, v_s=-1.0)


def test_z_step_matches_ode():
    """The exponential bristle update equals the ODE (2.28) solution at constant velocity."""
    p = _lugre()
    for v in (0.3, -2.0, 15.0):
        sol = solve_ivp(lambda _t, z, v=v: [p.z_dot(z[0], v)], (0, 0.01), [0.002], rtol=1e-12, atol=1e-15)
        assert p.z_step(0.002, v, 0.01) == pytest.approx(sol.y[0, -1], rel=1e-8, abs=1e-14)


def test_z_step_stiff_limit():
    """For sigma0 = 1e5 a long step lands on the steady deflection g(v) sgn(v) / sigma0 (2.32)."""
    p = _lugre(sigma0=1e5)
    assert p.z_step(0.0, 1.0, 1e-3) == pytest.approx(p.z_steady(1.0), rel=1e-12)
    assert p.z_step(0.0, -1.0, 1e-3) == pytest.approx(-float(p.g(-1.0)) / 1e5, rel=1e-12)


def test_steady_state_torque_asymmetric():
    """At constant speed the LuGre torque is g(v) sgn v + sigma2 v with the column of that direction."""
    p = _lugre()
    for v in (5.0, -5.0):
        z = p.z_steady(v)
        assert float(p.torque(z, v)) == pytest.approx(float(p.steady_state_torque(v)), rel=1e-12)
    assert float(p.steady_state_torque(-50.0)) == pytest.approx(-(1.708 + 0.0148 * 50.0), rel=1e-6)


@pytest.mark.parametrize("sigma0", [222.0, 1e5])
def test_stiff_arm_sticks_below_breakaway(sigma0):
    """A torque below tau_s holds the arm, within the presliding range, for sigma0 up to 1e5 at 1 ms."""
    m = load_model("acosta")
    p = _lugre(sigma0=sigma0, sigma1=2 * math.sqrt(sigma0 * 0.01))
    log = simulate(Plant(m, [ArmFriction(m, p)]), _Const(2.0), [0, math.pi, 0, 0], SimConfig(0.001, 1.0))
    assert np.all(np.isfinite(log.x))
    g = 2.930
    presliding = -(g / sigma0) * math.log(1.0 - 2.0 / g)  # quasi-static deflection of (2.28)
    first_substep = 1e-3**2 * 2.0 / 0.0065  # the one-substep lag of the friction at the step of u
    assert abs(log.x[-1, 0]) < 1.2 * presliding + first_substep
    assert abs(log.x[-1, 2]) < 1e-3
    assert abs(log.x[-1, 0] - log.x[500, 0]) < 0.05 * presliding + 1e-6


@pytest.mark.parametrize("sigma0", [1e4, 1e5])
def test_sliding_matches_stribeck_map(sigma0):
    """With stiff bristles the LuGre arm's speed after a second matches the static Stribeck map within 2%."""
    m = load_model("acosta")
    p = _lugre(sigma0=sigma0, sigma1=2 * math.sqrt(sigma0 * 0.01))
    plain = StribeckStatic(
        tau_c=(1.656, 1.708), tau_s=(2.930, 2.804), v_s=(0.93, 0.97), sigma2=(0.0163, 0.0148)
    )
    x0 = [0, math.pi, 0, 0]
    cfg = SimConfig(0.001, 1.0)
    a = simulate(Plant(m, [ArmFriction(m, p)]), _Const(3.5), x0, cfg).x[-1, 2]
    b = simulate(Plant(m, [ArmFriction(m, plain)]), _Const(3.5), x0, cfg).x[-1, 2]
    assert a == pytest.approx(b, rel=0.02)


def test_coulomb_sticks_exactly_and_breaks_away():
    """A static Coulomb map holds the arm exactly below tau_c and lets it go above."""
    m = load_model("acosta")
    fr = CoulombViscous(tau_c=1.0)
    x0 = [0, math.pi, 0, 0]
    held = simulate(Plant(m, [ArmFriction(m, fr)]), _Const(0.9), x0, SimConfig(0.001, 0.5)).x
    free = simulate(Plant(m, [ArmFriction(m, fr)]), _Const(1.1), x0, SimConfig(0.001, 0.5)).x
    # the first substep runs before the friction has seen the command (h^2 u / J)
    assert np.max(np.abs(held[:, 0])) < 1e-3**2 * 0.9 / 0.0065 * 1.5
    assert held[-1, 0] == pytest.approx(held[10, 0], abs=1e-9)
    # sliding forward under Coulomb friction = frictionless under u - tau_c
    ref = simulate(Plant(m), _Const(0.1), x0, SimConfig(0.001, 0.5)).x
    assert free[-1, 2] == pytest.approx(ref[-1, 2], rel=1e-3)


def test_pendulum_damping_decay():
    """With the arm held by Coulomb friction, (2.27) damps small swings at rate c_p / (2 J_pivot)."""
    m = load_model("acosta")
    cp = 2e-3
    plant = Plant(m, [ArmFriction(m, CoulombViscous(tau_c=10.0)), PendulumDamping(cp)])
    log = simulate(plant, _Const(0.0), [0, math.pi + 0.05, 0, 0], SimConfig(0.001, 4.0))
    rig = m.rig
    j = rig.pend_inertia_pivot
    e = log.energy - log.energy.min() + 0.0
    amp0 = np.max(np.abs(log.x[:500, 1] - math.pi))
    amp1 = np.max(np.abs(log.x[-500:, 1] - math.pi))
    rate = math.log(amp0 / amp1) / (log.t[-250] - log.t[250])
    assert rate == pytest.approx(cp / (2 * j), rel=0.1)
    assert np.isfinite(e).all()


def test_pendulum_damping_rejects_negative():
    """A negative damping constant raises a ValueError."""
    with pytest.raises(ValueError, match="c_p"):
        PendulumDamping(-1.0)


def test_dead_zone_describing_function():
    """The dead-zone describing function equals the first Fourier coefficient of its output."""
    dz = DeadZone(0.3)
    th = np.linspace(0, 2 * np.pi, 20001)[:-1]
    for amp in (0.4, 1.0, 5.0):
        out = dz(amp * np.sin(th))
        b1 = 2 * np.mean(out * np.sin(th)) / amp
        assert dz.describing_function(amp) == pytest.approx(b1, abs=1e-6)
    assert dz(0.2) == 0.0 and dz(1.0) == pytest.approx(0.7) and dz(-1.0) == pytest.approx(-0.7)


# ------------------------------------------------------------------ the one compiled law per friction model
_LAWS = (
    _lugre(),
    acosta_table2_lugre(),
    CoulombViscous(tau_c=(0.03, 0.02), sigma2=(1e-3, 2e-3)),
    StribeckStatic(tau_c=(0.02, 0.03), tau_s=(0.04, 0.05), v_s=(0.1, 0.2), sigma2=(1e-3, 0.0)),
)


def _g_closed(law, v):
    """(2.29) written out with the column of the direction of v (reference for the compiled law)."""
    k = 0 if v >= 0.0 else 1
    cols = (
        (law.tau_c, law.tau_c, (1.0, 1.0))
        if isinstance(law, CoulombViscous)
        else (law.tau_c, law.tau_s, law.v_s)
    )
    tc, ts, vs = (c[k] for c in cols)
    return tc + (ts - tc) * math.exp(-((v / vs) ** 2))


@pytest.mark.parametrize("law", _LAWS[:2], ids=["sigma0=222", "table2"])
def test_lugre_steady_state_is_the_closed_form(law):
    """The compiled z_step and kernel settle on z_ss = sgn(v) g(v) / sigma0, and (2.30) there is g(v) sgn(v) + sigma2 v."""
    from furuta_pin.plant.friction import friction_params, friction_z_step

    prm = friction_params(law, 0, True)
    for v in (0.05, 0.93, -0.4, 3.0, -12.0):
        g = _g_closed(law, v)
        z_ss = math.copysign(g, v) / law.sigma0
        tau_ss = math.copysign(g, v) + law.sigma2[0 if v > 0 else 1] * v
        h = 60.0 * g / (law.sigma0 * abs(v))  # 60 time constants of (2.28) at speed v: e^-60 of z0 remains
        assert law.z_step(1e-3, v, h) == pytest.approx(z_ss, rel=1e-13)
        assert friction_z_step(prm, 1e-3, v, h) == pytest.approx(z_ss, rel=1e-13)
        assert float(law.z_steady(v)) == pytest.approx(z_ss, rel=1e-15)
        assert float(law.torque(z_ss, v)) == pytest.approx(tau_ss, rel=1e-13)
        assert float(law.steady_state_torque(v)) == pytest.approx(tau_ss, rel=1e-15)
        assert float(law.z_dot(z_ss, v)) == pytest.approx(0.0, abs=1e-12 * abs(v))


def test_array_forms_are_the_scalar_law():
    """g, z_dot, (2.30), the static torques and z_series on arrays equal the scalar law element by element (==)."""
    rng = np.random.default_rng(11)
    v = np.concatenate([rng.normal(0.0, 1.0, 200), [0.0, -0.0, 1e-300, -5e-324]])
    z = rng.normal(0.0, 1e-3, v.size)
    for law in _LAWS:
        if isinstance(law, LuGreParams):
            assert [float(x) for x in law.g(v)] == [law.g(float(x)) for x in v]
            assert [float(x) for x in law.z_dot(z, v)] == [
                law.z_dot(float(a), float(b)) for a, b in zip(z, v)
            ]
            assert [float(x) for x in law.torque(z, v)] == [
                law.torque(float(a), float(b)) for a, b in zip(z, v)
            ]
            zs, zk = law.z_series(v, 1e-3, 2e-4), 2e-4
            for k, vk in enumerate(v):
                zk = law.z_step(zk, float(vk), 1e-3)
                assert zs[k + 1] == zk
            assert np.allclose(law.g(v), [_g_closed(law, float(x)) for x in v], rtol=1e-15, atol=0.0)
        torque = law.steady_state_torque if isinstance(law, LuGreParams) else law.torque
        assert [float(x) for x in torque(v)] == [float(torque(float(x))) for x in v]
        assert np.asarray(torque(v.reshape(6, -1))).shape == (6, v.size // 6)


@pytest.mark.parametrize("law", _LAWS[2:], ids=["coulomb", "stribeck"])
def test_set_valued_boundary_is_exactly_the_breakaway_level(law):
    """|v_free| = h w tau_s (exact in binary) sticks with F = tau_s; the next float slips with F = tau_s + sigma2 v1.

    From rest the level is g(0) = tau_s of the pushed direction's column (set_valued_level): the
    (+) level for a positive push, the (-) level for a negative one, the law's ``breakaway``.
    Sliding on, the level is (2.29) at the current speed with the column of the motion.
    """
    from furuta_pin.model.friction import static_implicit_step
    from furuta_pin.plant import friction as pf

    h, w = 2.0**-10, 2.0
    for sgn, k in ((1.0, 0), (-1.0, 1)):
        rest = law
        prm = pf.friction_params(rest, 0, True)
        ts = rest.tau_c[k] if isinstance(rest, CoulombViscous) else rest.tau_s[k]
        assert ts == rest.breakaway(sgn)
        at = sgn * h * w * ts
        for step in (pf._static_step(prm, 0.0, at, w, h), static_implicit_step(rest, 0.0, at, w, h)):
            assert step == (at / (h * w), 0.0)  # sticks, friction = the command = the breakaway level
            assert abs(step[0]) == ts
        beyond = np.nextafter(at, sgn * math.inf)
        s2 = rest.sigma2[k]
        v1 = sgn * (abs(beyond) - h * w * ts) / (1.0 + h * w * s2)
        for step in (pf._static_step(prm, 0.0, beyond, w, h), static_implicit_step(rest, 0.0, beyond, w, h)):
            assert step[1] == v1 and step[1] * sgn > 0.0  # slips
            assert step[0] == sgn * ts + s2 * v1
        # sliding on: the level is the map's at the current speed (2.29), the viscous column of the motion
        prm = pf.friction_params(law, 0, True)
        v0 = sgn * 0.15
        for F, v1 in (
            pf._static_step(prm, v0, sgn * 0.2, w, h),
            static_implicit_step(law, v0, sgn * 0.2, w, h),
        ):
            assert v1 == pytest.approx(sgn * 0.2 - h * w * F, rel=1e-15)
            assert F == pytest.approx(sgn * _g_closed(law, v0) + law.sigma2[k] * v1, rel=1e-15)


def test_lugre_implicit_step_solves_its_equations_and_dfdu_is_the_derivative():
    """The implicit step satisfies v1 = v_free - h w F with (2.30) on the exact z1; dF/du matches finite differences."""
    from furuta_pin.model.friction import lugre_implicit_step, phi
    from furuta_pin.plant import friction as pf

    rng = np.random.default_rng(5)
    h = 2.0**-10
    for law in _LAWS[:2]:
        prm = pf.friction_params(law, 0, True)
        for _ in range(50):
            z0, v0, v_free = rng.normal(0.0, 1e-3), rng.normal(0.0, 0.5), rng.normal(0.0, 0.5)
            w, ratio = rng.uniform(1.0, 500.0), rng.uniform(0.5, 1.5)
            g = _g_closed(law, v0)
            s2 = law.sigma2[0 if v_free >= 0.0 else 1]
            F, v1, c1 = lugre_implicit_step(law.sigma0, law.sigma1, s2, g, z0, v0, v_free, w, h)
            x = law.sigma0 * abs(v0) / g * h
            z1 = math.exp(-x) * z0 + h * phi(x) * v1
            scale = abs(F) + law.sigma0 * abs(z0) + 1.0
            assert v1 == pytest.approx(v_free - h * w * F, rel=1e-12, abs=1e-14)
            assert F == pytest.approx(
                law.sigma0 * z1 + law.sigma1 * (z1 - z0) / h + s2 * v1, abs=1e-12 * scale
            )
            # friction_predict's dF/du: a command du moves v_free by h w ratio du
            _, F0, dfdu = pf.friction_predict(prm, z0, v0, (v_free - v0) / h, w, h, ratio)
            du = 1e-6 * (1.0 + abs(v_free)) / (h * w * ratio)
            dv = h * w * ratio * du
            if (v_free - dv) * (v_free + dv) <= 0.0:
                continue  # the viscous column would change inside the difference
            fp = pf.friction_predict(prm, z0, v0, (v_free + dv - v0) / h, w, h, ratio)[1]
            fm = pf.friction_predict(prm, z0, v0, (v_free - dv - v0) / h, w, h, ratio)[1]
            assert dfdu == pytest.approx((fp - fm) / (2.0 * du), rel=1e-6)
            assert dfdu == pytest.approx(ratio * c1 * h * w / (1.0 + h * w * c1), rel=1e-15)


def test_plant_kernels_hold_no_copy_of_a_law():
    """The plant's friction module calls model.friction's compiled laws: no exp of its own, no Stribeck or phi formula."""
    import inspect

    from furuta_pin.plant import friction as pf

    src = inspect.getsource(pf)
    assert not any(f in src for f in ("math.exp", "np.exp", "expm1", "import math"))
    from furuta_pin.model import friction as mf

    for name in ("stribeck_g", "static_map_step", "lugre_implicit_step", "lugre_z_step"):
        assert getattr(pf, name) is getattr(mf, name)
