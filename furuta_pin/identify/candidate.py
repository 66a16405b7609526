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

A harmonic, ``[A *] sin(k*x + phi)`` or ``cos(...)`` with ``x`` one symbol and ``k``,
``phi`` numbers (the form the tracer writes for a position-periodic torque), is fitted
as the linear pair ``a sin(k x) + b cos(k x)``: the phase is then exact (least squares,
not the phase the text guessed), and the parameters are the amplitude ``c = hypot(a, b)``
and the fitted ``phase`` of the same function, ``c sin(k x + phase)``. Any other
expression has the one coefficient ``c``.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from dataclasses import dataclass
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
    "PHASE_DECIMALS",
    "Harmonic",
    "fold_linear",
    "harmonic_form",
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
PHASE_DECIMALS = 4  # [-] decimals of a printed phase [rad] (0.1 mrad)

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


@dataclass(frozen=True)
class Harmonic:
    """``c f(k*x + phase)`` with ``f`` sin or cos: a candidate fitted as a sine-cosine pair.

    Attributes:
        function: ``"sin"`` or ``"cos"``.
        k: the factor of the symbol [-] (periods per turn for an angle).
        symbol: the symbol ``x``.
        phase: the phase the text gives [rad].
    """

    function: str
    k: float
    symbol: str
    phase: float

    def text(self, phase: float, decimals: int | None = PHASE_DECIMALS) -> str:
        """The folded expression with another phase: ``sin(12*theta_arm + 0.4)``, ``sin(theta_arm - 3.1)``.

        ``decimals``: of the phase; None for every digit (see :func:`fold_linear`).
        """
        return f"{self.function}({fold_linear(self.k, self.symbol, phase, decimals)})"

    def pair_phase(self, a: float, b: float) -> float:
        """The phase of ``f(k x + phase)`` equal to ``(a sin + b cos)(k x) / hypot(a, b)`` [rad, (-pi, pi]]."""
        phi = math.atan2(b, a) - (0.5 * math.pi if self.function == "cos" else 0.0)
        return math.atan2(math.sin(phi), math.cos(phi))


def fold_linear(k: float, symbol: str, phase: float, decimals: int | None = None) -> str:
    """``k*symbol + phase`` written folded: no ``1*``, no ``+ -``, no ``+ 0``.

    ``decimals``: the phase rounded to this many decimals (:data:`PHASE_DECIMALS` for a
    printed trace); None keeps every digit (``repr``), for the expression a simulation evaluates.
    """
    kt = repr(float(k)).removesuffix(".0") if decimals is None else f"{k:.6g}"
    head = symbol if k == 1 else f"-{symbol}" if k == -1 else f"{kt}*{symbol}"
    p = float(phase) if decimals is None else round(float(phase), decimals)
    if p == 0:
        return head
    mag = repr(abs(p)) if decimals is None else f"{abs(p):g}"
    return f"{head} {'-' if p < 0 else '+'} {mag}"


def _number(node: ast.AST) -> float | None:
    """The value of a numeric literal (with unary signs), else None."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _number(node.operand)
        return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
    if (
        isinstance(node, ast.Constant)
        and isinstance(node.value, (int, float))
        and not isinstance(node.value, bool)
    ):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in _CONSTANTS:
        return _CONSTANTS[node.id]
    return None


def _scaled_symbol(node: ast.AST) -> tuple[float, str] | None:
    """``k*x``, ``x*k``, ``x``, ``-x`` -> ``(k, x)`` with ``x`` a symbol, else None."""
    if isinstance(node, ast.Name) and node.id in SYMBOLS:
        return 1.0, node.id
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        inner = _scaled_symbol(node.operand)
        return None if inner is None else (-inner[0], inner[1])
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        for num, sym in ((node.left, node.right), (node.right, node.left)):
            k = _number(num)
            if k is not None and isinstance(sym, ast.Name) and sym.id in SYMBOLS:
                return k, sym.id
    return None


def harmonic_form(expression: Expression) -> Harmonic | None:
    """The harmonic ``[A *] sin|cos(k*x [+- phi])`` an expression is, or None (see the module docstring)."""
    node = ast.parse(expression.text, mode="eval").body
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        if _number(node.left) is not None:
            node = node.right
        elif _number(node.right) is not None:
            node = node.left
    if not (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in ("sin", "cos")
        and len(node.args) == 1
    ):
        return None
    arg, phase = node.args[0], 0.0
    if isinstance(arg, ast.BinOp) and isinstance(arg.op, (ast.Add, ast.Sub)):
        sign = 1.0 if isinstance(arg.op, ast.Add) else -1.0
        right, left = _number(arg.right), _number(arg.left)
        if right is not None:
            arg, phase = arg.left, sign * right
        elif left is not None and isinstance(arg.op, ast.Add):
            arg, phase = arg.right, left
        else:
            return None
    lin = _scaled_symbol(arg)
    if lin is None or lin[0] == 0:
        return None
    return Harmonic(node.func.id, lin[0], lin[1], phase)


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
    elif sep and head.strip().isidentifier() and not rest.startswith("="):  # "name: EXPR", not "x := y"
        raise DataError(
            f"candidate {body.strip()!r}: expected {' or '.join(repr(j + ':') for j in JOINTS)} before the "
            f"expression, got {head.strip()!r}"
        )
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
        self.harmonic = harmonic_form(self.expression)
        self._pair = (
            None
            if self.harmonic is None
            else tuple(
                Expression(f"{f}({fold_linear(self.harmonic.k, self.harmonic.symbol, 0.0)})")
                for f in ("sin", "cos")
            )
        )

    def values(self, ctx: EffectContext, expression: Expression | None = None) -> np.ndarray:
        """Interval means of EXPR (or of ``expression``) (n,), the command held over each interval."""
        out = interval_values(ctx.prepared, expression or self.expression)
        if not np.all(np.isfinite(out)):
            k = int(np.flatnonzero(~np.isfinite(out))[0])
            raise DataError(
                f"candidate {self.expression.text!r}: not finite on the log at t = "
                f"{ctx.prepared.log.t[k]:.4g} s (e.g. sqrt of a negative number or a division by zero)"
            )
        return out

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """One column, EXPR on the joint (the torque ``c EXPR`` the model lacks); a harmonic's sine-cosine pair."""
        row = JOINTS.index(self.joint)
        cols = []
        for expression in self._pair or (self.expression,):
            col = np.zeros((ctx.n, 2))
            col[:, row] = self.values(ctx, expression)
            cols.append(col)
        return Design.linear(cols, ("a", "b") if self._pair else ("c",))

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"c": ...}`` [N m per unit of EXPR]; a harmonic's amplitude ``c`` [N m] and ``phase`` [rad]."""
        if self.harmonic is None:
            return {"c": float(coeffs[0])}
        a, b = float(coeffs[0]), float(coeffs[1])
        return {"c": math.hypot(a, b), "phase": self.harmonic.pair_phase(a, b)}

    def fitted_text(self, params: dict[str, float], decimals: int | None = PHASE_DECIMALS) -> str:
        """The expression with the fitted phase (a harmonic), in the grammar of ``--candidate``.

        ``decimals``: of the phase; None for every digit (the simulated expression).
        """
        if self.harmonic is None or "phase" not in params:
            return self.expression.text
        return self.harmonic.text(params["phase"], decimals)

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """EXPR itself."""
        return self.values(ctx)

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The torque ``c EXPR`` (a harmonic with its fitted phase)."""
        expression = self.expression
        if self.harmonic is not None and "phase" in params:
            expression = Expression(self.fitted_text(params, decimals=None))
        return CandidateComponent(expression, self.joint, params["c"], sim.start * sim.ts)
