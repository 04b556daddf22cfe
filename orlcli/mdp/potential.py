"""Shaping potentials written as arithmetic expressions: a whitelist parser and its interpreter.

``--phi`` takes a text such as ``s/2`` or ``sqrt(s) - 0.1*max(s, n-2)``. The text is
parsed into a Python AST with ``ast.parse(mode="eval")`` (parsing only: nothing is
compiled to code or run), every node is checked against the whitelist below, and
the checked tree is evaluated by the small recursive interpreter in this module,
on float64 arrays (one entry per state). There is no eval, exec, code object or
symbolic-maths parser anywhere on this path.

Grammar (anything else is refused, naming the offending part and its column)::

    expr   := number | s | n | expr OP expr | (+|-) expr | (expr) | FUNC(expr, ...)
    OP     := + | - | * | / | **
    FUNC   := sqrt exp log log2 log10 abs min max floor ceil sin cos tanh

- ``s`` is the state number (1..S with index base 1, 0..S-1 with index base 0);
  ``n`` is the number of states S.
- Numbers are decimal literals (``2``, ``0.5``, ``1e-3``), checked on their source text
  (``0x10``, ``0b1``, ``1_000`` are refused); no strings, complex numbers or booleans.
  ``log(x, b)`` is the base-b logarithm (b > 0, b != 1); ``min``/``max`` take 2 or more
  arguments. No comments: ``#`` is refused (Python would drop the rest of the text).
- Caps: at most ``MAX_LENGTH`` characters, nesting depth ``MAX_DEPTH``, ``MAX_NODES``
  nodes, and every exponent of ``**`` at most ``MAX_EXPONENT`` in absolute value
  (checked on its values, state by state).
- A potential, and every part of it, must be finite at every state: ``log(0)`` or
  ``1/(s-1)`` at s = 1 is an error naming the state (and ``1/(1/(s-1))`` names its part).
"""

from __future__ import annotations

import ast
import io
import math
import re
import tokenize
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from orlcli.errors import ConfigError

MAX_LENGTH = 200
MAX_DEPTH = 24
MAX_NODES = 120
MAX_EXPONENT = 100.0

#: The one name that is not an expression: Phi = V*_M, computed by the caller.
VSTAR = "vstar"

_VARIABLES = ("s", "n")


def _min(*args: np.ndarray) -> np.ndarray:
    out = args[0]
    for arg in args[1:]:
        out = np.minimum(out, arg)
    return out


def _max(*args: np.ndarray) -> np.ndarray:
    out = args[0]
    for arg in args[1:]:
        out = np.maximum(out, arg)
    return out


def _log(x: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    return np.log(x) if base is None else np.log(x) / np.log(base)


#: name -> (function on float arrays, fewest arguments, most arguments (None: any)).
_FUNCTIONS: dict[str, tuple[Callable[..., np.ndarray], int, int | None]] = {
    "sqrt": (np.sqrt, 1, 1),
    "exp": (np.exp, 1, 1),
    "log": (_log, 1, 2),
    "log2": (np.log2, 1, 1),
    "log10": (np.log10, 1, 1),
    "abs": (np.abs, 1, 1),
    "min": (_min, 2, None),
    "max": (_max, 2, None),
    "floor": (np.floor, 1, 1),
    "ceil": (np.ceil, 1, 1),
    "sin": (np.sin, 1, 1),
    "cos": (np.cos, 1, 1),
    "tanh": (np.tanh, 1, 1),
}

_BINARY: dict[type, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    ast.Add: np.add,
    ast.Sub: np.subtract,
    ast.Mult: np.multiply,
    ast.Div: np.divide,
    ast.Pow: np.power,
}
_BINARY_TEXT = {
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.MatMult: "@",
    ast.LShift: "<<",
    ast.RShift: ">>",
    ast.BitOr: "|",
    ast.BitXor: "^",
    ast.BitAnd: "&",
}

GRAMMAR = "'vstar' or an arithmetic expression in s and n (see docs/shape.md)"

#: Readable names for refused node kinds.
_KIND = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscript",
    ast.Lambda: "lambda",
    ast.ListComp: "list comprehension",
    ast.SetComp: "set comprehension",
    ast.DictComp: "dict comprehension",
    ast.GeneratorExp: "generator expression",
    ast.List: "list",
    ast.Tuple: "tuple",
    ast.Set: "set",
    ast.Dict: "dict",
    ast.Compare: "comparison",
    ast.BoolOp: "boolean operator",
    ast.IfExp: "conditional expression",
    ast.NamedExpr: "assignment expression ':='",
    ast.Starred: "starred argument",
    ast.JoinedStr: "f-string",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.Slice: "slice",
}


def _refuse(text: str, what: str, column: int | None = None) -> ConfigError:
    if column is not None:
        column += len(text) - len(text.lstrip())  # columns count from the text as typed
    where = "" if column is None else f" at column {column}"
    return ConfigError("phi", f"{GRAMMAR}: {what}{where}", text)


def _column(node: ast.AST) -> int:
    return getattr(node, "col_offset", 0) + 1


@dataclass(frozen=True)
class Potential:
    """A checked potential expression; ``values`` evaluates it on every state."""

    text: str
    tree: ast.Expression

    def values(self, n_states: int, index_base: int = 1) -> np.ndarray:
        """Phi at states numbered ``index_base .. index_base + n_states - 1``, as float64.

        Raises ``ConfigError('phi', ...)`` naming the first state where Phi or a part
        of it is not finite, where a log base is <= 0 or 1, or where an exponent
        exceeds the cap.
        """
        numbers = np.arange(n_states, dtype=float) + index_base
        env = {"s": numbers, "n": np.full(n_states, float(n_states))}
        with np.errstate(all="ignore"):
            out = _evaluate(self.tree.body, env, self.text, numbers, index_base)
            out = np.array(np.broadcast_to(out, numbers.shape), dtype=float)
        _require_finite(out, self.tree.body, self.text, numbers, index_base)  # constants, names
        return out


def parse_potential(text: str) -> Potential:
    """Check ``text`` against the grammar; raise ``ConfigError('phi', ...)`` if it is not in it."""
    if not isinstance(text, str):
        raise _refuse(str(text), "a text expression")
    if len(text) > MAX_LENGTH:
        raise _refuse(text, f"at most {MAX_LENGTH} characters ({len(text)} given)")
    if not text.strip():
        raise _refuse(text, "an empty expression")
    if not text.isprintable():
        raise _refuse(text, "one line of printable characters")
    if not text.isascii():  # also keeps AST offsets (UTF-8 bytes) equal to columns
        typed = text.lstrip()
        first = next(i for i, ch in enumerate(typed) if not ch.isascii())
        raise _refuse(text, f"ASCII characters only ({typed[first]!r})", first + 1)
    if text.strip() == VSTAR:
        raise _refuse(text, "'vstar' is a keyword, not an expression (handled by the caller)")
    typed = text.strip()
    if "#" in typed:  # Python would drop the rest as a comment; it is not part of the grammar
        raise _refuse(text, "comments ('#') are not allowed", typed.index("#") + 1)
    try:
        tree = ast.parse(typed, mode="eval")
    except SyntaxError as error:
        detail = _DETECTED_AT.sub("", error.msg or "invalid syntax").strip() or "invalid syntax"
        offset = error.offset
        if not offset or offset > len(typed):  # Python reports "unexpected end" as 0
            detail, offset = f"{detail} (the expression ends too early)", len(typed) + 1
        raise _refuse(text, f"syntax error: {detail}", offset) from None
    except (ValueError, RecursionError, MemoryError) as error:
        raise _refuse(text, f"unparsable: {error}") from None
    _check_tokens(typed, text)
    nodes = sum(1 for _ in ast.walk(tree))
    if nodes > MAX_NODES:
        raise _refuse(text, f"at most {MAX_NODES} syntax nodes ({nodes} given)")
    _check(tree.body, text, 1)
    return Potential(text, tree)


#: Decimal literals only: digits with an optional fraction and exponent (no 0x/0o/0b, no _).
_DECIMAL = re.compile(r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
#: Python appends "(detected at line 1)" to some messages; one line needs no line number.
_DETECTED_AT = re.compile(r"\s*\(detected at line \d+\)")


def _check_tokens(typed: str, text: str) -> None:
    """Refuse what the AST no longer shows: non-decimal spellings of numbers, any token
    that is not an operator, name or number (the tree check reports strings itself)."""
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(typed).readline))
    except (tokenize.TokenError, SyntaxError):  # pragma: no cover - ast.parse failed first
        raise _refuse(text, "syntax error: invalid syntax") from None
    for token in tokens:
        column = token.start[1] + 1
        if token.type == tokenize.NUMBER:
            if token.string[-1] in "jJ":
                continue  # complex: the tree check names it "complex literal"
            if not _DECIMAL.fullmatch(token.string):
                raise _refuse(
                    text,
                    f"number {token.string!r} is not a decimal literal (like 16, 0.5, 1e-3)",
                    column,
                )
        elif token.type == tokenize.COMMENT:  # pragma: no cover - '#' is refused earlier
            raise _refuse(text, "comments ('#') are not allowed", column)
        elif token.type not in _TOKEN_TYPES:
            raise _refuse(text, f"unexpected text {token.string!r}", column)


#: Token kinds a parsed expression may contain (strings and f-strings pass here and are
#: refused by the tree check with a clearer message; f-string tokens exist from 3.12).
_TOKEN_TYPES = {
    tokenize.OP,
    tokenize.NAME,
    tokenize.NUMBER,
    tokenize.STRING,
    tokenize.NEWLINE,
    tokenize.NL,
    tokenize.ENDMARKER,
    *(
        getattr(tokenize, kind)
        for kind in ("FSTRING_START", "FSTRING_MIDDLE", "FSTRING_END")
        if hasattr(tokenize, kind)
    ),
}


def _operator_column(node: ast.BinOp, text: str) -> int:
    """1-based column of a binary operator: the first character after the left operand
    that is neither a space nor a closing parenthesis."""
    stripped = text.strip()
    position = getattr(node.left, "end_col_offset", 0) or 0
    while position < len(stripped) and stripped[position] in " )":
        position += 1
    return position + 1


def _check(node: ast.AST, text: str, depth: int) -> None:
    """Refuse any node outside the grammar, before anything is evaluated."""
    if depth > MAX_DEPTH:
        raise _refuse(text, f"nesting deeper than {MAX_DEPTH}", _column(node))
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = "string" if isinstance(value, (str, bytes)) else type(value).__name__
            raise _refuse(
                text, f"{kind} literal {ast.unparse(node)[:30]} is not allowed", _column(node)
            )
        try:
            number = float(value)
        except OverflowError:
            raise _refuse(text, "a number too large for float64", _column(node)) from None
        if not math.isfinite(number):
            raise _refuse(text, "a finite number", _column(node))
        return
    if isinstance(node, ast.Name):
        if node.id not in _VARIABLES:
            hint = " (a function name must be called)" if node.id in _FUNCTIONS else ""
            raise _refuse(
                text, f"name '{node.id}' is not allowed, only s and n{hint}", _column(node)
            )
        return
    if isinstance(node, ast.BinOp):
        if type(node.op) not in _BINARY:
            symbol = _BINARY_TEXT.get(type(node.op), type(node.op).__name__)
            raise _refuse(text, f"operator '{symbol}' is not allowed", _operator_column(node, text))
        _check(node.left, text, depth + 1)
        _check(node.right, text, depth + 1)
        return
    if isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, (ast.UAdd, ast.USub)):
            symbol = "not" if isinstance(node.op, ast.Not) else "~"
            raise _refuse(text, f"operator '{symbol}' is not allowed", _column(node))
        _check(node.operand, text, depth + 1)
        return
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            _check(node.func, text, depth + 1)  # reports the attribute, lambda, ... itself
            raise _refuse(text, "only calls of listed functions by name", _column(node))
        name = node.func.id
        if name not in _FUNCTIONS:
            raise _refuse(
                text,
                f"function '{name}' is not allowed (allowed: {', '.join(_FUNCTIONS)})",
                _column(node),
            )
        if node.keywords:
            raise _refuse(text, f"keyword arguments to {name}()", _column(node.keywords[0].value))
        _, fewest, most = _FUNCTIONS[name]
        count = len(node.args)
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise _refuse(text, "starred argument is not allowed", _column(arg))
        if count < fewest or (most is not None and count > most):
            wanted = str(fewest) if fewest == most else f"{fewest}+" if most is None else "1 or 2"
            plural = "" if wanted == "1" else "s"
            raise _refuse(
                text, f"{name}() takes {wanted} argument{plural} ({count} given)", _column(node)
            )
        for arg in node.args:
            _check(arg, text, depth + 1)
        return
    if isinstance(node, ast.Attribute):
        column = getattr(node, "end_col_offset", 0) - len(node.attr)
        raise _refuse(text, f"attribute access '.{node.attr}' is not allowed", column)
    kind = _KIND.get(type(node), type(node).__name__)
    raise _refuse(text, f"{kind} is not allowed", _column(node))


def _evaluate(
    node: ast.AST,
    env: dict[str, np.ndarray],
    text: str,
    numbers: np.ndarray,
    index_base: int,
    root: bool = True,
) -> np.ndarray:
    """Interpret a checked node on float64 arrays (never reached for an unchecked tree).

    Every intermediate value must be finite at every state: ``1/(1/(s-1))`` or
    ``log(s, 0)`` must not pass because a later step happens to turn inf into 0.
    """
    if isinstance(node, ast.Constant):
        # _check let through int and float literals only
        return np.asarray(float(cast("int | float", node.value)))
    if isinstance(node, ast.Name):
        return env[node.id]

    def sub(child: ast.AST) -> np.ndarray:
        return _evaluate(child, env, text, numbers, index_base, root=False)

    if isinstance(node, ast.UnaryOp):
        operand = sub(node.operand)
        out = -operand if isinstance(node.op, ast.USub) else +operand
    elif isinstance(node, ast.BinOp):
        left = sub(node.left)
        right = sub(node.right)
        if isinstance(node.op, ast.Pow):
            exponent = np.broadcast_to(right, numbers.shape)
            too_big = np.flatnonzero(~(np.abs(exponent) <= MAX_EXPONENT))
            if too_big.size:
                i = int(too_big[0])
                raise _refuse(
                    text,
                    f"exponents of ** at most {MAX_EXPONENT:g} in absolute value "
                    f"({float(exponent[i])!r} at s = {numbers[i]:g})",
                    _column(node.right),
                )
        out = _BINARY[type(node.op)](left, right)
    elif isinstance(node, ast.Call):
        name = cast(ast.Name, node.func).id  # _check let through calls by name only
        args = [sub(arg) for arg in node.args]
        if name == "log" and len(args) == 2:
            base = np.broadcast_to(args[1], numbers.shape)
            bad = np.flatnonzero(~(base > 0.0) | (base == 1.0))
            if bad.size:
                i = int(bad[0])
                raise ConfigError(
                    "phi",
                    f"log(x, b) with a base b > 0 and b != 1 at every state: b = "
                    f"{float(base[i])!r} at state s = {int(numbers[i])} (index base {index_base})",
                    text,
                )
        out = _FUNCTIONS[name][0](*args)
    else:
        raise _refuse(text, f"{type(node).__name__} is not allowed", _column(node))
    _require_finite(out, node, text, numbers, index_base, root)
    return out


def _require_finite(
    values: np.ndarray,
    node: ast.AST,
    text: str,
    numbers: np.ndarray,
    index_base: int,
    root: bool = True,
) -> None:
    values = np.broadcast_to(values, numbers.shape)
    bad = np.flatnonzero(~np.isfinite(values))
    if not bad.size:
        return
    i = int(bad[0])
    # the whole expression is "Phi"; a part of it is named as Python writes it (shortened)
    label = "Phi" if root else ast.unparse(node)
    if len(label) > 40:
        label = label[:37] + "..."
    raise ConfigError(
        "phi",
        f"a potential finite at every state: {label} = {float(values[i])!r} at state "
        f"s = {int(numbers[i])} (index base {index_base})",
        text,
    )
