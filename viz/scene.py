"""The meshcat scene of a Furuta pendulum, drawn from its URDF through Pinocchio.

The rig's own visual geometry (base plate, motor body, arm, pendulum: the
``<visual>`` elements of the URDF, :func:`furuta_pin.description.write_urdf`)
is loaded by Pinocchio's :class:`pinocchio.visualize.MeshcatVisualizer`, and
placed by Pinocchio's forward kinematics. Three overlays are added under
``/meshcat/furuta/overlays``:

* ``tip``: a sphere on the pendulum tip (the URDF's fixed tip frame; without
  one, the point at twice the pendulum's centre-of-mass lever, the tip of a
  uniform rod), and ``trail/<k>``: fading dots where the tip was
  ``k * trail_spacing`` seconds ago;
* ``torque``: the commanded arm torque as a bar lying on the base plate, from
  the centre of a grey range outward along ``+x`` for a positive torque,
  ``-x`` for a negative one, full length at ``torque_scale``;
* the controller mode as the pendulum's colour (:data:`MODE_COLOURS`).

One :class:`FurutaScene` serves both views: :meth:`FurutaScene.show` pushes one
instant to a live viewer, :meth:`FurutaScene.animation` turns a whole run into a
meshcat animation (time slider, play button) for the HTML replay.

meshcat is imported lazily (importing :mod:`furuta_pin.viz` does not import it);
:func:`import_meshcat` raises :class:`MeshcatMissingError` with an install hint.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin

from furuta_pin.errors import FurutaError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.viz.trajectory import Sample, Trajectory

__all__ = [
    "MODE_COLOURS",
    "FurutaScene",
    "MeshcatMissingError",
    "SceneStyle",
    "import_meshcat",
]

_log = logging.getLogger(__name__)

INSTALL_HINT = "pip install meshcat  (or reinstall furuta_pin, which depends on it)"

#: Pendulum colour (r, g, b in [0, 1]) of the supervisor's modes (see controllers/base.py).
MODE_COLOURS: dict[str, tuple[float, float, float]] = {
    "swing_up": (0.95, 0.45, 0.10),  # orange
    "balance": (0.10, 0.65, 0.25),  # green
    "catch": (0.95, 0.80, 0.10),  # yellow
    "off": (0.55, 0.55, 0.55),  # grey
}
#: Colours given, in order of first appearance, to modes not in MODE_COLOURS.
_SPARE_COLOURS: tuple[tuple[float, float, float], ...] = (
    (0.20, 0.55, 0.90),
    (0.60, 0.30, 0.80),
    (0.85, 0.25, 0.55),
    (0.30, 0.75, 0.75),
    (0.55, 0.40, 0.20),
)

ROOT = "furuta"
OVERLAYS = f"{ROOT}/overlays"
TIP_NODE = f"{OVERLAYS}/tip"
TRAIL_NODE = f"{OVERLAYS}/trail"
TORQUE_NODE = f"{OVERLAYS}/torque/bar"
TORQUE_RANGE_NODE = f"{OVERLAYS}/torque/range"

_TIP_COLOUR = (0.80, 0.05, 0.15)
_TORQUE_COLOUR = (0.45, 0.20, 0.75)
_MIN_SCALE = 1e-4  # a zero scale makes a singular transform, which meshcat cannot decompose


class MeshcatMissingError(FurutaError, ImportError):
    """meshcat (needed by Pinocchio's MeshcatVisualizer) is not installed."""


def import_meshcat() -> ModuleType:
    """Import meshcat and the submodules the views use.

    Raises:
        MeshcatMissingError: meshcat is not installed (the message says how to install it).
    """
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.transformations
    except ImportError as exc:
        raise MeshcatMissingError(
            f"the meshcat view needs the meshcat package ({exc}); {INSTALL_HINT}"
        ) from None
    module: ModuleType = meshcat
    return module


def _rgb_int(rgb: Iterable[float]) -> int:
    r, g, b = (min(max(int(round(255 * float(c))), 0), 255) for c in list(rgb)[:3])
    return (r << 16) + (g << 8) + b


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _quaternion_xyzw(R: np.ndarray) -> list[float]:
    """three.js quaternion order (x, y, z, w) of a rotation matrix."""
    q = pin.Quaternion(np.asarray(R, dtype=float))
    q.normalize()
    return [float(q.x), float(q.y), float(q.z), float(q.w)]


@dataclass(frozen=True)
class SceneStyle:
    """What the scene shows and how.

    Attributes:
        trail_points: number of fading dots behind the tip marker (0: no trail).
        trail_spacing: time between two trail dots [s].
        show_torque: draw the commanded-torque bar.
        show_mode: colour the pendulum by controller mode.
        torque_scale: torque drawn at full bar length [N m]; None: the rig's
            torque limit, else the largest logged torque.
        background: uniform background colour (r, g, b in [0, 1]).
        show_grid: draw meshcat's ground grid.
        camera_direction: direction from the camera target to the camera (world frame).
        camera_distance: camera distance over the reach of the pendulum tip [-].
    """

    trail_points: int = 20
    trail_spacing: float = 0.03  # [s]
    show_torque: bool = True
    show_mode: bool = True
    torque_scale: float | None = None  # [N m]
    background: tuple[float, float, float] = (1.0, 1.0, 1.0)
    show_grid: bool = False
    camera_direction: tuple[float, float, float] = (1.0, 0.75, 0.45)
    camera_distance: float = 2.6  # [-]
    mode_colours: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(MODE_COLOURS))

    def __post_init__(self) -> None:
        if not (isinstance(self.trail_points, int) and self.trail_points >= 0):
            raise ValueError(f"trail_points must be an integer >= 0, got {self.trail_points!r}")
        if not (math.isfinite(self.trail_spacing) and self.trail_spacing > 0.0):
            raise ValueError(f"trail_spacing must be > 0 [s], got {self.trail_spacing}")
        if self.torque_scale is not None and not (
            math.isfinite(self.torque_scale) and self.torque_scale > 0.0
        ):
            raise ValueError(f"torque_scale must be > 0 [N m] or None, got {self.torque_scale}")
        if len(self.background) != 3 or not all(0.0 <= float(c) <= 1.0 for c in self.background):
            raise ValueError(f"background must be 3 numbers in [0, 1], got {self.background}")
        d = np.asarray(self.camera_direction, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0.0:
            raise ValueError(f"camera_direction must be a non-zero 3-vector, got {self.camera_direction}")
        if not (math.isfinite(self.camera_distance) and self.camera_distance > 0.0):
            raise ValueError(f"camera_distance must be > 0, got {self.camera_distance}")


class FurutaScene:
    """A Furuta rig in a meshcat viewer, with tip trail, torque bar and mode colour.

    Args:
        model: the rig's model; its URDF's ``<visual>`` elements are drawn.
        viewer: a ``meshcat.Visualizer`` (live, or recording for the HTML replay).
        style: what to draw.
        torque_hint: the largest torque to expect [N m], used for the bar's full
            length when neither ``style.torque_scale`` nor the rig's limit is known.

    Attributes:
        visual_model: Pinocchio's geometry model of the URDF's visuals.
        pendulum_nodes: meshcat paths of the pendulum's visuals (coloured by mode).
        torque_scale: the torque drawn at full bar length [N m].
    """

    def __init__(
        self,
        model: FurutaModel,
        viewer: Any,
        style: SceneStyle | None = None,
        *,
        torque_hint: float | None = None,
    ) -> None:
        import_meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        self.model = model
        self.viewer = viewer
        self.style = style if style is not None else SceneStyle()
        pm = model.pin_model
        self._data = pm.createData()
        self.visual_model = pin.buildGeomFromUrdfString(pm, model.description.xml, pin.GeometryType.VISUAL)
        self._visual_data = pin.GeometryData(self.visual_model)
        self._pv = MeshcatVisualizer(
            pm, None, self.visual_model, data=self._data, visual_data=self._visual_data
        )
        self._pv.initViewer(viewer=viewer)
        self._pv.loadViewerModel(rootNodeName=ROOT)
        pend = model.pend_joint_id
        self.visual_nodes = [
            self._pv.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in self.visual_model.geometryObjects
        ]
        self.pendulum_nodes = [
            name
            for name, g in zip(self.visual_nodes, self.visual_model.geometryObjects)
            if g.parentJoint == pend
        ]
        self._geom_ids = list(range(len(self.visual_model.geometryObjects)))
        self._tip_frame = (
            pm.getFrameId(model.description.tip_frame) if model.description.tip_frame is not None else None
        )
        self._tip_lever = 2.0 * np.asarray(pm.inertias[pend].lever, dtype=float)
        self._measure()
        self.torque_scale = self._pick_torque_scale(torque_hint)
        self._extra_modes: dict[str, tuple[float, float, float]] = {}
        self._shown_mode: str | None = None
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._add_overlays()
        self._set_view()

    # ------------------------------------------------------------------ setup
    def _measure(self) -> None:
        """Pivot height and tip reach at the zero configuration, to scale overlays and camera."""
        pm = self.model.pin_model
        q0 = self.model.to_pin_q(np.zeros(2))
        pin.forwardKinematics(pm, self._data, q0)
        pivot = np.asarray(self._data.oMi[self.model.pend_joint_id].translation, dtype=float)
        arm_axis = np.asarray(self._data.oMi[self.model.arm_joint_id].translation, dtype=float)
        tip = self.tip_position(np.zeros(2))
        self.arm_length = float(np.linalg.norm((pivot - arm_axis)[:2]))  # [m]
        self.pendulum_length = float(np.linalg.norm(tip - pivot))  # [m]
        self.pivot_height = float(pivot[2])  # [m]
        self.reach = float(math.hypot(self.arm_length, self.pendulum_length))  # [m]

    def _pick_torque_scale(self, torque_hint: float | None) -> float:
        if self.style.torque_scale is not None:
            return float(self.style.torque_scale)
        rig = self.model.rig
        if rig is not None and getattr(rig, "torque_limit", None):
            return float(rig.torque_limit)
        if torque_hint is not None and math.isfinite(torque_hint) and torque_hint > 0.0:
            return float(torque_hint)
        return 1.0

    def _add_overlays(self) -> None:
        mg = import_meshcat().geometry
        v = self.viewer
        r_tip = 0.035 * self.reach
        v[TIP_NODE].set_object(mg.Sphere(r_tip), mg.MeshLambertMaterial(color=_rgb_int(_TIP_COLOUR)))
        n = self.style.trail_points
        for k in range(n):
            opacity = 0.55 * (1.0 - k / max(n, 1)) + 0.05
            material = mg.MeshLambertMaterial(
                color=_rgb_int(_TIP_COLOUR), transparent=True, opacity=float(opacity)
            )
            v[f"{TRAIL_NODE}/{k}"].set_object(mg.Sphere(0.6 * r_tip), material)
        if self.style.show_torque:
            half, width, height = self._torque_geometry()
            grey = mg.MeshLambertMaterial(color=_rgb_int((0.75, 0.75, 0.78)), transparent=True, opacity=0.6)
            v[TORQUE_RANGE_NODE].set_object(mg.Box([2.0 * half, 0.5 * width, 0.5 * height]), grey)
            v[TORQUE_RANGE_NODE].set_transform(_translation(self._torque_origin()))
            v[TORQUE_NODE].set_object(
                mg.Box([1.0, width, height]), mg.MeshLambertMaterial(color=_rgb_int(_TORQUE_COLOUR))
            )

    def _torque_geometry(self) -> tuple[float, float, float]:
        """Half range, width and height of the torque bar [m]."""
        return self.arm_length, 0.08 * self.arm_length, 0.05 * self.arm_length

    def _torque_origin(self) -> np.ndarray:
        """The bar's zero point: on the base plate, in front of the motor (+y side)."""
        _, _, height = self._torque_geometry()
        return np.array([0.0, 1.3 * self.arm_length, 0.012 + 0.5 * height])

    def _set_view(self) -> None:
        v = self.viewer
        bg = [float(c) for c in self.style.background]
        v["/Background"].set_property("top_color", bg)
        v["/Background"].set_property("bottom_color", bg)
        v["/Axes"].set_property("visible", False)
        v["/Grid"].set_property("visible", bool(self.style.show_grid))
        target = np.array([0.0, 0.0, 0.8 * self.pivot_height])
        d = np.asarray(self.style.camera_direction, dtype=float)
        d = d / np.linalg.norm(d) * self.style.camera_distance * self.reach
        # The viewer's orbit controls look at the world origin whatever the transform of
        # /Cameras/default, so the rig is shifted to put the target at the origin (the
        # placements of its nodes, relative to /meshcat/furuta, are unchanged).
        v[ROOT].set_transform(_translation(-target))
        # The camera's offset lives in three.js's y-up frame: (x, z, -y) of the world's.
        v["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(d[0]), float(d[2]), float(-d[1])]
        )

    # --------------------------------------------------------------- geometry
    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """World position [m] of the pendulum tip at angles ``q = (theta_arm, theta_pend)``."""
        pm = self.model.pin_model
        pin.forwardKinematics(pm, self._data, self.model.to_pin_q(q))
        if self._tip_frame is not None:
            pin.updateFramePlacement(pm, self._data, self._tip_frame)
            return np.array(self._data.oMf[self._tip_frame].translation, dtype=float)
        return np.array(self._data.oMi[self.model.pend_joint_id].act(self._tip_lever), dtype=float)

    def visual_placements(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """The 4x4 world placement of every URDF visual, by meshcat path, at angles ``q``."""
        pm = self.model.pin_model
        pin.forwardKinematics(pm, self._data, self.model.to_pin_q(q))
        pin.updateGeometryPlacements(pm, self._data, self.visual_model, self._visual_data)
        return {
            name: np.array(self._visual_data.oMg[i].homogeneous)
            for name, i in zip(self.visual_nodes, self._geom_ids)
        }

    def torque_bar(self, tau: float | None) -> tuple[np.ndarray, np.ndarray]:
        """Centre position [m] and scale [-] of the torque bar for torque ``tau`` [N m].

        The bar's length is ``arm_length * clip(tau / torque_scale, -1, 1)``; it starts at
        the range's centre and points along ``+x`` for a positive torque.
        """
        half, _, _ = self._torque_geometry()
        ratio = 0.0 if tau is None else float(np.clip(tau / self.torque_scale, -1.0, 1.0))
        length = half * ratio
        centre = self._torque_origin() + np.array([0.5 * length, 0.0, 0.0])
        return centre, np.array([max(abs(length), _MIN_SCALE), 1.0, 1.0])

    def mode_colour(self, mode: str | None) -> tuple[float, float, float] | None:
        """The pendulum colour of a mode (None: keep the URDF's colour)."""
        if mode is None or not self.style.show_mode:
            return None
        if mode in self.style.mode_colours:
            return tuple(float(c) for c in self.style.mode_colours[mode])  # type: ignore[return-value]  # mode colours are RGB triples, checked in SceneStyle
        if mode not in self._extra_modes:
            self._extra_modes[mode] = _SPARE_COLOURS[len(self._extra_modes) % len(_SPARE_COLOURS)]
        return self._extra_modes[mode]

    def trail(self, tip_at: Any, t: float) -> list[np.ndarray]:
        """Trail dot positions: ``tip_at(t - k * spacing)`` for k = 1 .. trail_points."""
        s = self.style.trail_spacing
        return [tip_at(t - (k + 1) * s) for k in range(self.style.trail_points)]

    # ------------------------------------------------------------------- live
    def show(self, sample: Sample) -> None:
        """Push one instant to the viewer: the rig's pose, tip and trail, torque bar, mode colour."""
        q = np.asarray(sample.x, dtype=float)[:2]
        for name, T in self.visual_placements(q).items():
            self.viewer[name].set_transform(T)
        tip = self.tip_position(q)
        self.viewer[TIP_NODE].set_transform(_translation(tip))
        self._history.append((float(sample.t), tip))
        horizon = (self.style.trail_points + 1) * self.style.trail_spacing
        while len(self._history) > 2 and self._history[1][0] < sample.t - horizon:
            self._history.popleft()
        times = np.array([h[0] for h in self._history])
        tips = np.array([h[1] for h in self._history])

        def tip_at(time: float) -> np.ndarray:
            return np.array([np.interp(time, times, tips[:, j]) for j in range(3)])

        for k, p in enumerate(self.trail(tip_at, float(sample.t))):
            self.viewer[f"{TRAIL_NODE}/{k}"].set_transform(_translation(p))
        if self.style.show_torque:
            centre, scale = self.torque_bar(sample.tau)
            T = _translation(centre)
            T[:3, :3] = np.diag(scale)
            self.viewer[TORQUE_NODE].set_transform(T)
        colour = self.mode_colour(sample.mode)
        if colour is not None and sample.mode != self._shown_mode:
            for name in self.pendulum_nodes:
                self.viewer[name].set_property("color", [*colour, 1.0])
            self._shown_mode = sample.mode

    # -------------------------------------------------------------- animation
    def animation(self, trajectory: Trajectory, fps: float = 30.0) -> Any:
        """The whole run as a ``meshcat.animation.Animation`` (frame ``k`` at ``t0 + k / fps``).

        Args:
            trajectory: the run.
            fps: animation frames per second of run time.

        Returns:
            The animation, for ``viewer.set_animation``.
        """
        mc = import_meshcat()
        anim = mc.animation.Animation(default_framerate=fps)
        times = trajectory.frame_times(fps)
        t0 = float(trajectory.t[0])

        def tip_at(time: float) -> np.ndarray:
            return self.tip_position(trajectory.state_at(max(time, t0))[:2])

        for time in times:
            sample = trajectory.at(float(time))
            frame = anim.at_frame(self.viewer, float((time - t0) * fps))
            q = sample.x[:2]
            for name, T in self.visual_placements(q).items():
                frame[name].set_transform(T)
            frame[TIP_NODE].set_property("position", "vector3", self.tip_position(q).tolist())
            for k, p in enumerate(self.trail(tip_at, float(time))):
                frame[f"{TRAIL_NODE}/{k}"].set_property("position", "vector3", p.tolist())
            if self.style.show_torque:
                centre, scale = self.torque_bar(sample.tau)
                frame[TORQUE_NODE].set_property("position", "vector3", centre.tolist())
                frame[TORQUE_NODE].set_property("scale", "vector3", scale.tolist())
            colour = self.mode_colour(sample.mode)
            if colour is not None:
                for name in self.pendulum_nodes:
                    # The mesh (with the material) is the node's "<object>" child.
                    frame[f"{name}/<object>"].set_property("material.color", "color", list(colour))
        _log.debug("animation: %d frames at %g fps over %.3f s", len(times), fps, trajectory.duration)
        return anim

    def pose(self, sample: Sample) -> None:
        """Set the static pose (what shows before an animation starts) to one instant."""
        self._history.clear()
        self._shown_mode = None
        self.show(sample)
