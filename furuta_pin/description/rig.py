"""Rigs as data: the physical parameters of a Furuta pendulum and the presets.

A :class:`Rig` is the single place where a physical constant lives. Everything
else (the URDF, the Pinocchio model, the closed forms, the controllers' gains)
is derived from it.

Geometry and sign convention (the package's, shared with Hernández-Guzmán (15.6)):

* the arm turns about the vertical ``+z`` axis, ``theta_arm`` positive
  counter-clockwise seen from above;
* the pendulum pivot sits at distance ``arm_length`` along the arm;
* ``theta_pend = 0`` is upright; a positive ``theta_pend`` tilts the pendulum
  towards the arm's direction of positive rotation, so that the centre of mass
  is at ``(L0 cos a - l1 sin p sin a, L0 sin a + l1 sin p cos a, l1 cos p)``.

Inertia assumption. The pendulum's inertia tensor at its centre of mass is
``pend_inertia = (Jxx, Jyy, Jzz)`` in the pendulum frame: ``x`` along the pivot
axis, ``z`` along the rod, ``y`` completing the frame. With the *physical*
assumption the arm's inertia matrix entry gains ``Jzz cos^2 p + Jyy sin^2 p``
from the pendulum's own rotation. The textbook (15.9) and Kasahara (14) drop
that term: their pendulum has rotary inertia about the pivot axis only. Choose
``inertia_model="planar"`` to reproduce them exactly. The planar tensor
``diag(Jxx, 0, 0)`` breaks the triangle inequality, so no URDF carries it: the
URDF always holds the physical tensor and :class:`furuta_pin.model.dynamics.FurutaModel`
projects the pendulum's inertia onto its pivot axis in memory.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal, cast

from furuta_pin.errors import RigError
from furuta_pin.validate import require_number

if TYPE_CHECKING:
    from furuta_pin.model.friction import CoulombViscous, LuGreParams, StribeckStatic

__all__ = ["Rig", "PRESETS", "DEFAULT_RIG", "get_rig", "preset_names"]

InertiaModel = Literal["physical", "planar"]
Drive = Literal["torque", "voltage"]


def _positive(name: str, value: float) -> None:
    require_number(f"Rig field '{name}'", value)


def _non_negative(name: str, value: float) -> None:
    require_number(f"Rig field '{name}'", value, bound="non_negative")


@dataclass(frozen=True)
class Rig:
    """Physical parameters of a Furuta pendulum.

    Attributes are SI. ``sources`` maps a field name to the citation of its
    value, so that a reader can trace every number; it is read-only (a
    :class:`types.MappingProxyType` over a private copy of the mapping given), so
    no rig, preset or caller can change another's citations.
    """

    name: str
    arm_inertia: float  # [kg m^2] I0: arm + rotor about the motor axis, pendulum excluded
    arm_length: float  # [m] L0: motor axis to pendulum pivot
    arm_mass: float  # [kg] arm mass (only for base tilt and visuals; no effect when level)
    arm_com: float  # [m] distance of the arm's centre of mass from the motor axis
    pend_mass: float  # [kg] m1
    pend_com: float  # [m] l1: pivot to the pendulum's centre of mass
    pend_length: float  # [m] total length of the pendulum (visuals, tip marker)
    pend_inertia: tuple[float, float, float]  # [kg m^2] (Jxx, Jyy, Jzz) at the COM
    g: float = 9.81  # [m/s^2]
    inertia_model: InertiaModel = "physical"
    ts: float = 0.01  # [s] the rig's control sample period
    encoder_ppr: tuple[int, int] = (400, 1000)  # [pulses/rev] arm, pendulum
    quadrature: int = 4  # [counts/pulse] decoding factor
    torque_limit: float = math.inf  # [N m] actuator saturation
    voltage_limit: float = math.inf  # [V] amplifier saturation
    motor_km: float = 0.0  # [N m/A] torque constant (= back-emf constant kb [V s/rad])
    motor_r: float = 0.0  # [Ohm] armature resistance
    motor_l: float = 0.0  # [H] armature inductance
    arm_friction: LuGreParams | CoulombViscous | StribeckStatic | None = None  # arm joint law
    pend_damping: float = 0.0  # [N m s/rad] viscous damping of the pendulum bearing (2.27)
    arm_damping: float = 0.0  # [N m s/rad] viscous damping of the arm bearing (without back-EMF)
    drive: Drive = "torque"  # what the controller commands: arm torque, or the motor voltage
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self) -> None:
        if not isinstance(self.sources, Mapping):
            raise RigError(
                f"Rig field 'sources' must be a mapping of field name to citation, got {self.sources!r}"
            )
        object.__setattr__(self, "sources", MappingProxyType(dict(self.sources)))
        if not isinstance(self.name, str) or not self.name:
            raise RigError("Rig field 'name' must be a non-empty string")
        for name in (
            "arm_inertia",
            "arm_length",
            "pend_mass",
            "pend_com",
            "pend_length",
            "g",
            "ts",
        ):
            _positive(name, getattr(self, name))
        for name in ("torque_limit", "voltage_limit"):
            require_number(f"Rig field '{name}'", getattr(self, name), allow_inf=True)
        for name in ("arm_mass", "arm_com", "motor_km", "motor_r", "motor_l", "pend_damping", "arm_damping"):
            _non_negative(name, getattr(self, name))
        if self.pend_com > self.pend_length:
            raise RigError(
                f"Rig field 'pend_com' ({self.pend_com}) must not exceed 'pend_length' ({self.pend_length})"
            )
        if self.drive not in ("torque", "voltage"):
            raise RigError(f"Rig field 'drive' must be 'torque' or 'voltage', got {self.drive!r}")
        if self.drive == "voltage" and not (
            self.motor_km > 0 and self.motor_r > 0 and math.isfinite(self.voltage_limit)
        ):
            raise RigError(
                "Rig field 'drive' is 'voltage': 'motor_km' and 'motor_r' must be > 0 and "
                "'voltage_limit' finite"
            )
        if self.inertia_model not in ("physical", "planar"):
            raise RigError(
                f"Rig field 'inertia_model' must be 'physical' or 'planar', got {self.inertia_model!r}"
            )
        jxx, jyy, jzz = _triple("pend_inertia", self.pend_inertia)
        _check_principal("pend_inertia", (jxx, jyy, jzz))
        if len(self.encoder_ppr) != 2 or any(int(c) != c or c <= 0 for c in self.encoder_ppr):
            raise RigError(
                f"Rig field 'encoder_ppr' must be two positive integers (arm, pendulum), "
                f"got {self.encoder_ppr!r}"
            )
        if int(self.quadrature) != self.quadrature or self.quadrature <= 0:
            raise RigError(f"Rig field 'quadrature' must be a positive integer, got {self.quadrature!r}")
        if self.link_arm_izz() < 0.0:
            raise RigError(
                f"Rig field 'arm_inertia' ({self.arm_inertia:g}) is smaller than "
                f"arm_mass * arm_com^2 ({self.arm_mass * self.arm_com**2:g} kg m^2)"
            )

    def __getstate__(self) -> dict[str, Any]:
        """The fields for pickle and :func:`copy.deepcopy`, ``sources`` as a plain dict (a proxy does not pickle)."""
        state = dict(self.__dict__)
        state["sources"] = dict(self.sources)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore the fields of :meth:`__getstate__`, ``sources`` read-only again."""
        for key, value in state.items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "sources", MappingProxyType(dict(self.sources)))

    # ------------------------------------------------------------------ derived
    @property
    def J1(self) -> float:
        """Pendulum inertia about the pivot-parallel axis through its COM, Jxx [kg m^2]."""
        return float(self.pend_inertia[0])

    @property
    def pend_inertia_pivot(self) -> float:
        """Pendulum inertia about its pivot axis, J1 + m1 l1^2 [kg m^2]."""
        return self.J1 + self.pend_mass * self.pend_com**2

    @property
    def counts_per_rev(self) -> tuple[int, int]:
        """Encoder counts per revolution after quadrature decoding (arm, pendulum)."""
        return (int(self.encoder_ppr[0] * self.quadrature), int(self.encoder_ppr[1] * self.quadrature))

    def link_arm_izz(self) -> float:
        """Axial inertia of the arm link about its own COM, as written to the URDF [kg m^2].

        The URDF's arm link carries I0 minus the parallel-axis part of its mass;
        the pendulum's share of the arm's inertia comes from the pendulum link.
        """
        return self.arm_inertia - self.arm_mass * self.arm_com**2

    def planar(self) -> Rig:
        """This rig under the planar inertia assumption of (15.9) and Kasahara (14)."""
        return dataclasses.replace(self, inertia_model="planar")

    def physical(self) -> Rig:
        """This rig under the physical (full tensor) inertia assumption."""
        return dataclasses.replace(self, inertia_model="physical")

    def replace(self, **changes: object) -> Rig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]  # changes are Rig fields, checked by __post_init__


def _triple(name: str, value: object) -> tuple[float, float, float]:
    try:
        items = tuple(float(v) for v in cast("Iterable[Any]", value))  # not iterable: TypeError
    except (TypeError, ValueError):
        raise RigError(f"Rig field '{name}' must be three numbers (Jxx, Jyy, Jzz)") from None
    if len(items) != 3:
        raise RigError(f"Rig field '{name}' must be three numbers (Jxx, Jyy, Jzz), got {len(items)}")
    jxx, jyy, jzz = items
    return jxx, jyy, jzz


def _check_principal(name: str, moments: tuple[float, float, float]) -> None:
    """Principal moments must be >= 0 and satisfy the triangle inequality."""
    if any(not math.isfinite(m) or m < 0.0 for m in moments):
        raise RigError(f"Rig field '{name}' must hold finite moments >= 0, got {moments}")
    a, b, c = moments
    tol = 1e-12 * max(a, b, c, 1e-300)
    if a > b + c + tol or b > a + c + tol or c > a + b + tol:
        raise RigError(
            f"Rig field '{name}' {moments} breaks the triangle inequality "
            "(each moment must be <= the sum of the other two)"
        )


# ---------------------------------------------------------------------- presets
def _hernandez_guzman() -> Rig:
    m1, l1, L0, J1 = 0.02218, 0.129, 0.1550, 0.0001845
    return Rig(
        name="hernandez_guzman",
        arm_inertia=0.00023849,
        arm_length=L0,
        arm_mass=0.027,
        arm_com=L0 / 2,
        pend_mass=m1,
        pend_com=l1,
        pend_length=2 * l1,
        # Slender body: the COM inertia about y equals J1, about the rod ~ 0.
        pend_inertia=(J1, J1, 0.0),
        g=9.81,
        ts=0.01,
        encoder_ppr=(400, 1000),
        quadrature=4,
        torque_limit=0.0368 * 2.5,
        voltage_limit=10.0,
        motor_km=0.0368,
        motor_r=2.4,
        motor_l=0.03,
        sources={
            "arm_inertia": "Hernandez-Guzman Table 15.1, I0 (section 15.5 derives 2.4005e-4 from its parts; see docs/models.md)",
            "arm_length": "Hernandez-Guzman Table 15.1, L0",
            "arm_mass": "Hernandez-Guzman section 15.5, m0 = 0.027 kg",
            "arm_com": "uniform stick of length L0 (section 15.5, I_s = m0 L0^2 / 3)",
            "pend_mass": "Hernandez-Guzman Table 15.1, m1",
            "pend_com": "Hernandez-Guzman Table 15.1, l1",
            "pend_length": "Hernandez-Guzman section 15.5, a stick of length 2 l1",
            "pend_inertia": "Jxx = J1 of Table 15.1; Jyy = J1, Jzz = 0 by the slender-body assumption",
            "g": "Hernandez-Guzman Table 15.1",
            "ts": "Hernandez-Guzman section 15.9, Ts = 10 ms",
            "encoder_ppr": "Hernandez-Guzman section 15.8: 400 (arm) and 1000 (pendulum) pulses/rev",
            "quadrature": "C++ listing of section 15.10: escb = pi/(2 pprb), i.e. x4 decoding",
            "torque_limit": "km * IM = 0.0368 * 2.5 N m (C++ listing, current limit IM = 2.5 A)",
            "voltage_limit": "C++ listing, VM = 10 V",
            "motor_km": "sections 15.7 and 15.8, km = kb = 0.0368",
            "motor_r": "section 15.7, R = 2.4 Ohm",
            "motor_l": "section 15.7, L = 0.03 H",
        },
    )


def _acosta() -> Rig:
    from furuta_pin.model.friction import ACOSTA_CP, acosta_table2_lugre

    m, two_l, r = 0.0679, 0.14, 0.235
    l = two_l / 2
    m_arm, j_motor = 0.2869, 0.0012
    j_com = m * two_l**2 / 12.0  # uniform rod (Acosta assumes a linear mass distribution)
    return Rig(
        name="acosta",
        arm_inertia=j_motor + m_arm * r**2 / 3.0,
        arm_length=r,
        arm_mass=m_arm,
        arm_com=r / 2,
        pend_mass=m,
        pend_com=l,
        pend_length=two_l,
        pend_inertia=(j_com, j_com, 0.0),
        g=9.81,
        ts=0.001,
        encoder_ppr=(1024, 2000),
        quadrature=1,
        torque_limit=15.0,
        arm_friction=acosta_table2_lugre(),
        pend_damping=ACOSTA_CP,
        sources={
            "arm_inertia": "Acosta Table 1 motor inertia 0.0012 plus the arm (Table 1 mass 0.2869, length 0.235) "
            "as a uniform rod about its end, m r^2 / 3 (a uniform-rod assumption; Table 1 gives no arm inertia)",
            "arm_length": "Acosta Table 1, length of the arm r",
            "arm_mass": "Acosta Table 1, mass of the arm",
            "arm_com": "uniform-rod assumption, r / 2",
            "pend_mass": "Acosta Table 1, mass of the pendulum",
            "pend_com": "Acosta (2.1)-(2.5): linear mass distribution over 2l, COM at l; Table 1 length 0.14 read as 2l",
            "pend_length": "Acosta Table 1, length of the pendulum (2l)",
            "pend_inertia": "uniform thin rod of length 2l: J_com = m (2l)^2 / 12 about x and y, 0 about the rod",
            "ts": "Acosta Appendix A: dSPACE DS1102, minimal sample time 1 ms (the period used is not printed)",
            "encoder_ppr": "Acosta Appendix A: 2000 (pendulum) and 1024 (arm) pulses per revolution",
            "quadrature": "Acosta Appendix A states pulses per revolution, no decoding factor",
            "torque_limit": "Acosta Appendix A: DC motor maximum torque 15 N m",
            "arm_friction": "Acosta Table 2 LuGre, per-K entries times K = 7.4 N m/V (docs/friction.md)",
            "pend_damping": "Acosta section 2.3: the law (2.27); the value 2.26e-5 N m s/rad of the bearing's c_p is the one the text states after it",
        },
    )


def _kasahara() -> Rig:
    m_p, i_p, L_a, L_p = 2.37e-2, 1.76e-4, 8.0e-2, 20.0e-2
    m_a, l_a, i_a_com = 4.32e-2, 3.10e-2, 1.10e-5
    return Rig(
        name="kasahara",
        arm_inertia=i_a_com + m_a * l_a**2,
        arm_length=L_a,
        arm_mass=m_a,
        arm_com=l_a,
        pend_mass=m_p,
        pend_com=L_p / 2,
        pend_length=L_p,
        pend_inertia=(i_p, i_p, 0.0),
        g=9.81,
        ts=0.005,
        encoder_ppr=(1024, 1024),
        quadrature=4,
        sources={
            "arm_inertia": "Kasahara section 4: printed I_a = 1.10e-5 about the arm COM (its parts give 2.74e-5, see docs/models.md), moved to the motor axis with m_a l_a^2",
            "arm_length": "Kasahara section 4, L_a = 8.0e-2",
            "arm_mass": "Kasahara section 4, m_a = 4.32e-2",
            "arm_com": "Kasahara section 4, l_a = 3.10e-2",
            "pend_mass": "Kasahara section 4, m_p = 2.37e-2",
            "pend_com": "not printed; assumed L_p / 2",
            "pend_length": "Kasahara section 4, L_p = 20.0e-2",
            "pend_inertia": "Kasahara section 4, I_p = 1.76e-4 about the COM; slender body (Jyy = Jxx, Jzz = 0)",
            "ts": "Kasahara section 3.2, T = 0.005 s",
            "encoder_ppr": "not printed; 1024 assumed",
            "quadrature": "not printed; x4 assumed",
            "torque_limit": "unknown: the paper names no motor (section 4 lists only the rotor's mass "
            "m_mot = 1.09e-2 kg and refers the other parts to a thesis, ref. [2]); no limit (math.inf)",
        },
    )


def _qube_servo2() -> Rig:
    mr, Lr, mp, Lp = 0.095, 0.085, 0.024, 0.129
    j_motor, j_hub = 4.0e-6, 0.6e-6
    jp_com = mp * Lp**2 / 12.0
    km, rm, v_max = 0.042, 8.4, 10.0
    damping = (
        "br = 1e-3 (arm) and bp = 5e-5 (pendulum) N m s/rad of Quanser's qube3_rotpen_param.m "
        "(Quanser teaching repository, 6_teaching/1_Controls/Qube_Servo_3/sp6_pendulum_control/"
        "1b_lqr_control/digital_twin/matlab/; commented 'damping tuned heuristically to match "
        "QUBE-Sero 2 response'; docs/peers.md)"
    )
    return Rig(
        name="qube_servo2",
        arm_inertia=j_motor + j_hub + mr * Lr**2 / 3.0,
        arm_length=Lr,
        arm_mass=mr,
        arm_com=Lr / 2,
        pend_mass=mp,
        pend_com=Lp / 2,
        pend_length=Lp,
        pend_inertia=(jp_com, jp_com, 0.0),
        g=9.81,
        ts=0.002,
        encoder_ppr=(512, 512),
        quadrature=4,
        torque_limit=km * v_max / rm,
        voltage_limit=v_max,
        motor_km=km,
        motor_r=rm,
        motor_l=1.16e-3,
        arm_damping=1.0e-3,
        pend_damping=5.0e-5,
        drive="voltage",
        sources={
            "arm_inertia": "QUBE-Servo 2 User Manual, system parameters: rotor Jm = 4.0e-6, hub Jh = 0.6e-6; arm mr Lr^2/3 is derived (uniform rod pivoted at its end, the assumption Quanser's qube3_rotpen_param.m also makes: Jr = mr r^2/3); the manual gives only mr and Lr",
            "arm_length": "QUBE-Servo 2 User Manual: rotary arm length Lr = 0.085 m",
            "arm_mass": "QUBE-Servo 2 User Manual: rotary arm mass mr = 0.095 kg",
            "pend_mass": "QUBE-Servo 2 User Manual: pendulum mass mp = 0.024 kg",
            "pend_length": "QUBE-Servo 2 User Manual: pendulum length Lp = 0.129 m",
            "pend_com": "derived: uniform rod, Lp / 2 (Quanser's qube3_rotpen_param.m: l = Lp/2)",
            "pend_inertia": "derived: uniform thin rod, mp Lp^2/12 about its COM (Quanser's qube3_rotpen_param.m: Jp = mp Lp^2/3 about the pivot); Jzz = 0 by the slender-body assumption",
            "encoder_ppr": "QUBE-Servo 2 User Manual: 2048 counts/rev in quadrature (512 lines)",
            "torque_limit": "derived: stall torque km Vmax / Rm = 0.042 x 10 / 8.4 = 0.05 N m (at rest; "
            "the back-EMF lowers it by km^2 w / Rm when the arm turns)",
            "voltage_limit": "QUBE-Servo 2 User Manual: amplifier +-10 V",
            "motor_km": "QUBE-Servo 2 User Manual: kt = km = 0.042",
            "motor_r": "QUBE-Servo 2 User Manual: Rm = 8.4 Ohm",
            "motor_l": "QUBE-Servo 2 User Manual: Lm = 1.16 mH",
            "arm_damping": damping + "; the back-EMF km^2 / Rm = 2.1e-4 comes from the motor model on top",
            "pend_damping": damping,
            "drive": "QUBE-Servo 2 User Manual: the amplifier is commanded in volts (+-10 V)",
            "ts": "not from a document: a 500 Hz loop is assumed",
            "arm_com": "derived: uniform rod, Lr / 2 (not in the manual)",
        },
    )


PRESETS: dict[str, Rig] = {
    rig.name: rig for rig in (_hernandez_guzman(), _acosta(), _kasahara(), _qube_servo2())
}
DEFAULT_RIG = "hernandez_guzman"


def preset_names() -> list[str]:
    """Names of the built-in rigs, default first."""
    return [DEFAULT_RIG] + sorted(n for n in PRESETS if n != DEFAULT_RIG)


def get_rig(name: str = DEFAULT_RIG) -> Rig:
    """Return a preset by name.

    Raises:
        RigError: the name is unknown; the message lists the valid names.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise RigError(f"unknown rig {name!r}; valid names: {', '.join(preset_names())}") from None
