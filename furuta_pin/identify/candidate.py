"""A user's candidate effect: a torque expression in the state and command, parsed safely.

``--candidate "EXPR"`` (or ``"pendulum: EXPR"``) adds the torque ``e_joint = c EXPR``
with one linear coefficient ``c`` [N m per unit of EXPR], fitted and selected like a
library effect (:mod:`.select`), reported before and after, and saved with the model
(:mod:`.saved_model`). The joint is the arm unless the text starts with ``pendulum:``.

The parser never calls ``eval``: it walks Python's abstract syntax tree and accepts
only the names ``theta_arm``, ``theta_pend``, ``dtheta_arm``, ``dtheta_pend`` [rad,
rad/s], ``tau`` [N m] (the command), ``t`` [s] and ``pi``; the functions ``sin``,
``cos``, ``tanh``, ``sign``, ``abs``, ``exp``, ``sqrt`` of one argument; numbers; and
``+ - * / **``. Anything else raises :class:`~furuta_pin.errors.DataError` naming
the symbol. The expression is evaluated on numpy arrays (the log) and on floats
(the simulator's plant component) by the same tree.

Regressor. Over each hold interval the command is held (ZOH), so the interval mean
of the torque is the trapezoid mean of ``EXPR`` at the interval's two ends with the
interval's command, the same rule as every library effect.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.plant.base import PlantComponent

if TYPE_CHECKING:
    from furuta_pin.identify.regression import Prepared

__all__ = [
    "FUNCTIONS",
    "SYMBOLS",
    "CandidateComponent",
    "CandidateEffect",
    "Expression",
    "interval_values",
    "parse_candidate",
]

SYMBOLS: tuple[str, ...] = ("theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend", "tau", "t")
FUNCTIONS: dict[str, Callable[..., object]] = {
    "sin": np.sin,
    "cos": np.cos,
    "tanh": np.tanh,
    "sign": np.sign,
    "abs": np.abs,
    "exp": np.exp,
    "sqrt": np.sqrt,
}
_CONSTANTS = {"pi": math.pi}
_BINARY: dict[type, Callable[[object, object], object]] = {
    ast.Add: lambda a, b: a + b,  # type: ignore[operator]  # operands are numbers or arrays (the parser admits no other)
    ast.Sub: lambda a, b: a - b,  # type: ignore[operator]  # operands are numbers or arrays (the parser admits no other)
    ast.Mult: lambda a, b: a * b,  # type: ignore[operator]  # operands are numbers or arrays (the parser admits no other)
    ast.Div: lambda a, b: a / b,  # type: ignore[operator]  # operands are numbers or arrays (the parser admits no other)
    ast.Pow: lambda a, b: a**b,  # type: ignore[operator]  # operands are numbers or arrays (the parser admits no other)
}
_UNARY: dict[type, Callable[[object], object]] = {ast.USub: lambda a: -a, ast.UAdd: lambda a: a}  # type: ignore[operator]  # operands are numbers or arrays (the parser admits no other)
JOINTS = ("arm", "pendulum")

Node = Callable[[dict[str, object]], object]


def _allowed() -> str:
    return f"names {', '.join(SYMBOLS)}, pi; functions {', '.join(FUNCTIONS)}; numbers and + - * / **"


def _compile(node: ast.AST, text: str, used: set[str]) -> Node:
    """The evaluator of one syntax-tree node (raises DataError on anything outside the allow-list)."""
    if isinstance(node, ast.Expression):
        return _compile(node.body, text, used)
    if (
        isinstance(node, ast.Constant)
        and isinstance(node.value, (int, float))
        and not isinstance(node.value, bool)
    ):
        value = float(node.value)
        return lambda env: value
    if isinstance(node, ast.Name):
        name = node.id
        if name in _CONSTANTS:
            value = _CONSTANTS[name]
            return lambda env: value
        if name in SYMBOLS:
            used.add(name)
            return lambda env: env[name]
        raise DataError(f"candidate {text!r}: unknown symbol {name!r}; allowed: {_allowed()}")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        op = _BINARY[type(node.op)]
        a, b = _compile(node.left, text, used), _compile(node.right, text, used)
        return lambda env: op(a(env), b(env))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        uop = _UNARY[type(node.op)]
        a = _compile(node.operand, text, used)
        return lambda env: uop(a(env))
    if isinstance(node, ast.Call):
        fname = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
        if fname not in FUNCTIONS:
            raise DataError(f"candidate {text!r}: unknown function {fname!r}; allowed: {_allowed()}")
        if len(node.args) != 1 or node.keywords:
            raise DataError(f"candidate {text!r}: function {fname!r} takes exactly one argument")
        fn = FUNCTIONS[fname]
        a = _compile(node.args[0], text, used)
        return lambda env: fn(a(env))
    what = ast.unparse(node) if hasattr(ast, "unparse") else type(node).__name__
    raise DataError(f"candidate {text!r}: unsupported syntax {what!r}; allowed: {_allowed()}")


class Expression:
    """A parsed torque expression (see the module docstring).

    Args:
        text: the expression, e.g. ``"sin(24*theta_arm + 0.3)"``.

    Raises:
        DataError: it does not parse, or names an unknown symbol or function.
    """

    def __init__(self, text: str) -> None:
        self.text = str(text).strip()
        if not self.text:
            raise DataError("candidate '': expected an expression in the state and command")
        try:
            tree = ast.parse(self.text, mode="eval")
        except SyntaxError as exc:
            raise DataError(
                f"candidate {self.text!r}: does not parse ({exc.msg} at column {exc.offset})"
            ) from None
        self.symbols: set[str] = set()
        self._root = _compile(tree, self.text, self.symbols)

    def __call__(self, **values: object) -> np.ndarray:
        """The expression at the given values of the symbols (arrays broadcast)."""
        with np.errstate(all="ignore"):
            out = self._root(values)
        return np.asarray(out, dtype=float)


def parse_candidate(text: str) -> tuple[str, Expression]:
    """``"[arm: | pendulum:] EXPR"`` -> ``(joint, Expression)``.

    Raises:
        DataError: see :class:`Expression`.
    """
    joint = "arm"
    body = str(text)
    head, sep, rest = body.partition(":")
    if sep and head.strip() in JOINTS:
        joint, body = head.strip(), rest
    return joint, Expression(body)


def _env(prep: Prepared, k: slice, tau: np.ndarray) -> dict[str, np.ndarray]:
    q, v, t = prep.q[k], prep.v[k], prep.log.t[k]
    return {
        "theta_arm": q[:, 0],
        "theta_pend": q[:, 1],
        "dtheta_arm": v[:, 0],
        "dtheta_pend": v[:, 1],
        "tau": tau,
        "t": t - prep.log.t[0],
    }


def interval_values(prep: Prepared, expression: Expression) -> np.ndarray:
    """Interval means (n,) of ``expression`` on a prepared log: trapezoid, the command held (ZOH)."""
    n = prep.n
    tau = prep.tau
    a = expression(**_env(prep, slice(0, n), tau))
    b = expression(**_env(prep, slice(1, n + 1), tau))
    out: np.ndarray = 0.5 * (np.broadcast_to(a, (n,)) + np.broadcast_to(b, (n,)))
    return out


class CandidateComponent(PlantComponent):
    """The torque ``c EXPR`` on one joint in simulation; a clock state when EXPR uses ``t``.

    Args:
        expression: the parsed expression.
        joint: ``"arm"`` or ``"pendulum"``.
        c: the coefficient [N m per unit of EXPR].
        t0: the time at the start of the run [s] (the log's time since its start).
    """

    name = "candidate"

    def __init__(self, expression: Expression, joint: str, c: float, t0: float = 0.0) -> None:
        self.expression = expression
        self.row = JOINTS.index(joint)
        self.c = float(c)
        self.t0 = float(t0)
        self.n_states = 1 if "t" in expression.symbols else 0

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """The clock at the run's start (if EXPR uses ``t``)."""
        return np.full(self.n_states, self.t0)

    def derivative(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The clock advances at 1 s/s."""
        return np.ones(self.n_states)

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """``c EXPR`` on the joint [N m]."""
        t = float(z[0]) if self.n_states else 0.0
        val = float(
            self.expression(
                theta_arm=x[0], theta_pend=x[1], dtheta_arm=x[2], dtheta_pend=x[3], tau=float(u), t=t
            )
        )
        out = np.zeros(2)
        out[self.row] = self.c * val if math.isfinite(val) else 0.0
        return out


class CandidateEffect(Effect):
    """A user's expression as an effect: ``e_joint = c EXPR``, parameter ``c``.

    Args:
        text: ``"[arm: | pendulum:] EXPR"``.

    Raises:
        DataError: see :class:`Expression`.
    """

    summary: ClassVar[str] = "e_joint = c EXPR"

    def __init__(self, text: str) -> None:
        self.joint, self.expression = parse_candidate(text)
        self.name = f"candidate[{self.joint}: {self.expression.text}]"  # type: ignore[misc]  # per-instance name and summary of the candidate
        self.summary = f"e_{self.joint} = c ({self.expression.text})"  # type: ignore[misc]  # per-instance name and summary of the candidate
        self.text = f"{self.joint}: {self.expression.text}"

    def values(self, ctx: EffectContext) -> np.ndarray:
        """Interval means of EXPR (n,), the command held over each interval."""
        out = interval_values(ctx.prepared, self.expression)
        if not np.all(np.isfinite(out)):
            k = int(np.flatnonzero(~np.isfinite(out))[0])
            raise DataError(
                f"candidate {self.expression.text!r}: not finite on the log at t = "
                f"{ctx.prepared.log.t[k]:.4g} s (e.g. sqrt of a negative number or a division by zero)"
            )
        return out

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """One column, EXPR on the joint (the torque ``c EXPR`` the model lacks)."""
        col = np.zeros((ctx.n, 2))
        col[:, JOINTS.index(self.joint)] = self.values(ctx)
        return Design.linear([col], ("c",))

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"c": ...}`` [N m per unit of EXPR]."""
        return {"c": float(coeffs[0])}

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """EXPR itself."""
        return self.values(ctx)

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The torque ``c EXPR``."""
        return CandidateComponent(self.expression, self.joint, params["c"], sim.start * sim.ts)
