"""The plant-component interface: what a friction law, a motor or a damper gives the simulator.

See :mod:`furuta_pin.sim.simulator` for how the simulator composes components with
the rigid-body model. This module imports nothing from the rest of the package,
so that parameter modules (friction laws, motors) can be imported by
:mod:`furuta_pin.description.rig` without a cycle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "COMPONENT_DAMPING",
    "COMPONENT_FRICTION",
    "COMPONENT_VOLTAGE_MOTOR",
    "ComponentKernel",
    "PlantComponent",
]

#: Kernel codes of the components the compiled simulator runs (:class:`ComponentKernel`):
#: :class:`~furuta_pin.plant.friction.PendulumDamping`, :class:`~furuta_pin.plant.friction.JointFriction`,
#: :class:`~furuta_pin.plant.drive.VoltageMotor`.
COMPONENT_DAMPING, COMPONENT_FRICTION, COMPONENT_VOLTAGE_MOTOR = 1, 2, 3


@dataclass(frozen=True)
class ComponentKernel:
    """A plant component as the compiled simulator runs it (returned by a component's ``kernel()``).

    A component without a ``kernel()`` method (or whose ``kernel()`` returns ``None``) makes the
    run fall back to Pinocchio, and the run names it.

    Attributes:
        code: which kernel (``COMPONENT_*`` above).
        params: its parameter vector (float64).
        restore: called after a compiled sample with the largest ``|state[0]|`` over its substeps
            (the voltage motor's peak current), or ``None``.
    """

    code: int
    params: np.ndarray
    restore: Callable[[float], None] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", np.ascontiguousarray(self.params, dtype=float).reshape(-1))


class PlantComponent:
    """A piece of the plant beside the rigid bodies (see the module docstring).

    Subclasses override what they need; the defaults are a stateless component
    that applies no torque.

    Attributes:
        name: a label.
        n_states: number of internal states.
        is_actuator: the component turns the command into the arm torque.
        implicit: the states are advanced by :meth:`substep_update`, not by RK4.
    """

    name: str = "component"
    n_states: int = 0
    is_actuator: bool = False
    implicit: bool = False

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """Internal state at the start of a run, shape (n_states,)."""
        return np.zeros(self.n_states)

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """Generalised torques (arm, pendulum) [N m] on the joints."""
        return np.zeros(2)

    def derivative(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """``dz/dt``, shape (n_states,)."""
        return np.zeros(self.n_states)

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """The new internal state after a substep of length ``h`` (implicit components)."""
        return z
