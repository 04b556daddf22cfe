"""The potential parser: legal expressions evaluate correctly, hostile ones are refused unrun."""

from __future__ import annotations

import ast
import builtins
import math
from pathlib import Path

import numpy as np
import pytest

from orlcli.errors import ConfigError
from orlcli.mdp.potential import MAX_LENGTH, parse_potential

S = 6
STATES = np.arange(1, S + 1, dtype=float)

# (expression, independent per-state computation with s = 1..6 and n = 6)
LEGAL = [
    ("s/2", lambda s, n: s / 2),
    ("0", lambda s, n: 0.0),
    ("-s", lambda s, n: -s),
    ("+s", lambda s, n: s),
    ("1.5e-1*s + 2", lambda s, n: 0.15 * s + 2),
    ("s**2 - 3*s", lambda s, n: s**2 - 3 * s),
    ("2**s", lambda s, n: 2.0**s),
    ("(s - 1) / (n - 1)", lambda s, n: (s - 1) / (n - 1)),
    ("sqrt(s)", lambda s, n: math.sqrt(s)),
    ("exp(-s)", lambda s, n: math.exp(-s)),
    ("log(s)", lambda s, n: math.log(s)),
    ("log(s, 2)", lambda s, n: math.log(s, 2)),
    ("log2(s) + log10(s)", lambda s, n: math.log2(s) + math.log10(s)),
    ("abs(s - 3.5)", lambda s, n: abs(s - 3.5)),
    ("min(s, 3)", lambda s, n: min(s, 3)),
    ("max(s, n - 2, 2)", lambda s, n: max(s, n - 2, 2)),
    ("floor(s/4) + ceil(s/4)", lambda s, n: math.floor(s / 4) + math.ceil(s / 4)),
    ("sin(s) * cos(s) + tanh(s)", lambda s, n: math.sin(s) * math.cos(s) + math.tanh(s)),
    ("  s / 2  ", lambda s, n: s / 2),
    ("((((s))))", lambda s, n: s),
    ("s ** 0.5 ** 2", lambda s, n: s ** (0.5**2)),
    ("-(s - n) ** 2 / 10", lambda s, n: -((s - n) ** 2) / 10),
    (".5*s + 5. + 1E2", lambda s, n: 0.5 * s + 105.0),
    ("log(s + 1, 0.5)", lambda s, n: math.log(s + 1, 0.5)),
]


def potential_values(text: str, n_states: int, index_base: int) -> np.ndarray:
    return parse_potential(text).values(n_states, index_base)


@pytest.mark.parametrize(("text", "reference"), LEGAL, ids=[t for t, _ in LEGAL])
def test_legal_expressions_match_python(text: str, reference) -> None:
    got = potential_values(text, S, index_base=1)
    expected = [float(reference(s, S)) for s in range(1, S + 1)]
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-14)


def test_index_base_zero_numbers_from_zero() -> None:
    np.testing.assert_array_equal(potential_values("s", 4, index_base=0), [0, 1, 2, 3])
    np.testing.assert_array_equal(potential_values("n + 0*s", 4, index_base=0), [4, 4, 4, 4])


# (expression, a fragment the message must contain)
HOSTILE = [
    ("__import__('os').system('touch {marker}')", "attribute access '.system'"),
    ("__import__('os')", "function '__import__' is not allowed"),
    ("eval('1')", "function 'eval' is not allowed"),
    ("exec('import os')", "function 'exec' is not allowed"),
    ("open('{marker}', 'w')", "function 'open' is not allowed"),
    ("s.__class__", "attribute access '.__class__'"),
    ("().__class__.__bases__[0].__subclasses__()", "attribute access"),
    ("(lambda: 1)()", "lambda"),
    ("[x for x in (1, 2)]", "list comprehension"),
    ("{x for x in (1,)}", "set comprehension"),
    ("sum(x for x in (1, 2))", "function 'sum'"),
    ("'hello'", "string literal"),
    ("b'x'", "string literal"),
    ("f'{s}'", "f-string"),
    ("x + 1", "name 'x'"),
    ("os", "name 'os'"),
    ("sqrt", "name 'sqrt' is not allowed, only s and n (a function name must be called)"),
    ("s[0]", "subscript"),
    ("(s, n)", "tuple"),
    ("[s]", "list"),
    ("{'a': 1}", "dict"),
    ("s if s > 1 else 0", "conditional expression"),
    ("s > 1", "comparison"),
    ("s and n", "boolean operator"),
    ("not s", "operator 'not'"),
    ("~s", "operator '~'"),
    ("s // 2", "operator '//'"),
    ("s % 2", "operator '%'"),
    ("s @ s", "operator '@'"),
    ("s << 2", "operator '<<'"),
    ("(y := 2)", "assignment expression"),
    ("sqrt(x=s)", "keyword arguments"),
    ("max(*s)", "starred argument"),
    ("sqrt(s, 2)", "sqrt() takes 1 argument (2 given)"),
    ("min(s)", "min() takes 2+ arguments (1 given)"),
    ("log()", "log() takes 1 or 2 arguments (0 given)"),
    ("True", "bool literal"),
    ("None", "NoneType literal"),
    ("1j", "complex literal"),
    ("...", "ellipsis literal"),
    ("s ** 1000", "exponents of ** at most 100"),
    ("9 ** 9 ** 9", "exponents of ** at most 100"),
    ("2 ** s ** 3", "exponents of ** at most 100"),
    ("s +", "syntax error"),
    ("s; import os", "syntax error"),
    ("import os", "syntax error"),
    ("", "an empty expression"),
    ("s\n+1", "one line of printable characters"),
    ("s" + " + s" * 60, f"at most {MAX_LENGTH} characters"),
    ("-" * 40 + "s", "nesting deeper than"),
    ("sqrt(" * 30 + "s" + ")" * 30, "nesting deeper than"),
    ("s+" * 70 + "s", "syntax nodes"),
    ("log(s - 1)", "finite at every state: Phi = -inf at state s = 1"),
    ("1 / (s - 3)", "finite at every state: Phi = inf at state s = 3"),
    ("sqrt(-s)", "finite at every state: Phi = nan at state s = 1"),
    ("exp(1000)", "finite at every state"),
    ("1e400", "a finite number"),
    # comments would hide text from the tree (and reach titles as markup/mathtext)
    ("s/2 # [/bad]", "comments ('#') are not allowed at column 5"),
    ("s/2 # $\\nope$", "comments ('#') are not allowed at column 5"),
    ("#", "comments ('#') are not allowed at column 1"),
    # the whole message, not the part before the first "("
    ("(", "syntax error: '(' was never closed at column 1"),
    ("sqrt(s", "syntax error: '(' was never closed at column 5"),
    ("'abc", "syntax error: unterminated string literal at column 1 "),
    ("s +", "syntax error: invalid syntax (the expression ends too early) at column 4"),
    # decimal literals only
    ("0x10", "number '0x10' is not a decimal literal"),
    ("s * 0b1", "number '0b1' is not a decimal literal (like 16, 0.5, 1e-3) at column 5"),
    ("0o17", "number '0o17' is not a decimal literal"),
    ("1_000 * s", "number '1_000' is not a decimal literal"),
    # function domains
    ("log(s, 0)", "log(x, b) with a base b > 0 and b != 1 at every state: b = 0.0 at state s = 1"),
    ("log(s, 1)", "b = 1.0 at state s = 1"),
    ("log(s, 3 - s)", "b = 1.0 at state s = 2"),
    ("log(s, -2)", "b = -2.0 at state s = 1"),
    ("log(s, s)", "b = 1.0 at state s = 1"),
    ("1 / (1 / (s - 1))", "a potential finite at every state: 1 / (s - 1) = inf at state s = 1"),
    ("sqrt(s - 3) * 0", "sqrt(s - 3) = nan at state s = 1"),
    ("tanh(exp(1000))", "exp(1000) = inf at state s = 1"),
    ("vstar", "'vstar' is a keyword"),
]


@pytest.fixture
def tripwires(monkeypatch, tmp_path: Path):
    """Record any use of eval/exec/__import__/open and any compile() beyond AST-only."""
    calls: list[str] = []
    real_compile = builtins.compile
    real_import = builtins.__import__

    def spy(name, real=None):
        def wrapper(*args, **kwargs):
            calls.append(name)
            if real is None:
                raise AssertionError(f"{name} was called")
            return real(*args, **kwargs)

        return wrapper

    def guarded_compile(source, filename, mode, flags=0, *args, **kwargs):
        if not flags & ast.PyCF_ONLY_AST:
            calls.append(f"compile to code ({mode})")
        return real_compile(source, filename, mode, flags, *args, **kwargs)

    def guarded_import(name, *args, **kwargs):
        if name in ("os", "subprocess", "shutil"):
            calls.append(f"import {name}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "eval", spy("eval"))
    monkeypatch.setattr(builtins, "exec", spy("exec"))
    monkeypatch.setattr(builtins, "compile", guarded_compile)
    monkeypatch.setattr(builtins, "__import__", guarded_import)
    return calls, tmp_path / "marker"


@pytest.mark.parametrize(("text", "fragment"), HOSTILE, ids=[h[0][:40] for h in HOSTILE])
def test_hostile_or_malformed_expressions_are_refused_unrun(text, fragment, tripwires) -> None:
    calls, marker = tripwires
    text = text.replace("{marker}", str(marker))
    with pytest.raises(ConfigError) as info:
        potential_values(text, S, index_base=1)
    error = info.value
    assert error.field == "phi"
    message = error.message()
    assert message.startswith("--phi accepts ")
    assert fragment in message, message
    assert calls == []
    assert not marker.exists()


def test_error_points_at_the_offending_column() -> None:
    text = "__import__('os').system('echo hi')"
    with pytest.raises(ConfigError) as info:
        parse_potential(text)
    assert "attribute access '.system' is not allowed at column 17" in info.value.message()
    assert text[16] == "."  # column 17 (1-based) is the dot of .system
    with pytest.raises(ConfigError) as info:
        parse_potential("s + 2 * foo")
    assert "name 'foo' is not allowed, only s and n at column 9" in info.value.message()
    with pytest.raises(ConfigError) as info:
        parse_potential("  s.real")  # columns count from the text as typed
    assert "at column 4" in info.value.message()
    for text, column in [("s // 2", 3), ("(s) %  2", 5), (" s<<1", 3), (" s + é", 6)]:
        with pytest.raises(ConfigError) as info:
            parse_potential(text)
        assert f"at column {column} " in info.value.message(), (text, info.value.message())


def test_parse_checks_before_evaluating() -> None:
    # an illegal node anywhere is refused even where evaluation would never reach it
    with pytest.raises(ConfigError, match="function 'open'"):
        parse_potential("0 * open('x')")
    potential = parse_potential("s/2")
    assert potential.text == "s/2"
    np.testing.assert_array_equal(potential.values(3, 1), [0.5, 1.0, 1.5])
    np.testing.assert_array_equal(potential.values(3, 0), [0.0, 0.5, 1.0])


def test_the_tripwires_would_catch_a_naive_evaluator(tripwires) -> None:
    calls, _ = tripwires
    with pytest.raises(AssertionError):
        builtins.eval("1 + 1")
    builtins.compile("1", "<x>", "eval")
    assert calls == ["eval", "compile to code (eval)"]
