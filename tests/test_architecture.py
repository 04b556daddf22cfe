"""docs/architecture.md is a true map, and the dependency rules it states hold.

The map names every package and module of orlcli, each once, and nothing that does not
exist. The rules are checked on the source: every import (at the top of a module or inside
a function) and every call that opens a file.
"""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "architecture.md"
PACKAGE = ROOT / "orlcli"

#: The engines, and below them the layers the engines build on.
ENGINES = ("experiments", "algos", "envs", "mdp", "policies")
LOWER = ("algos", "envs", "mdp", "policies")
#: What no engine and no top-level module imports: the command line, the writers, the
#: report, and the libraries of terminals and figures.
FRONT = ("orlcli.cli", "orlcli.output", "orlcli.report", "typer", "rich", "matplotlib")
#: The imports the page names as exceptions to its rules, by module.
EXCEPTIONS = {"envs/doublepole_env.py": {"orlcli.output.animation"}}
#: Calls that open a file: ``open``, ``os.open``/``os.fdopen``, ``Path`` reads and writes,
#: and numpy's and matplotlib's file savers and loaders.
OPENERS = {
    "open",
    "fdopen",
    "read_text",
    "write_text",
    "read_bytes",
    "write_bytes",
    "load",
    "loadtxt",
    "save",
    "savetxt",
    "savez",
    "tofile",
    "fromfile",
    "savefig",
}
#: A line of the map: indentation (two spaces a level), a name, then its description.
ENTRY = re.compile(r"^(?P<indent>(?:  )*)(?P<name>[a-z_0-9]+(?:\.py|/))\s+(?P<about>\S.*)$")


def _map_block() -> list[str]:
    text = PAGE.read_text(encoding="utf-8")
    block = text.split("```text\norlcli/", 1)[1].split("```", 1)[0]
    return ("orlcli/" + block).splitlines()


def _map_paths() -> list[str]:
    """Every name on the map, as a path relative to the repository (packages end in ``/``)."""
    paths: list[str] = []
    stack: list[str] = []
    for line in _map_block():
        entry = ENTRY.match(line)
        assert entry, f"not a map entry (indentation, name, description): {line!r}"
        depth = len(entry["indent"]) // 2
        assert depth <= len(stack), f"indented below no package: {line!r}"
        del stack[depth:]
        path = "".join(stack) + entry["name"]
        paths.append(path)
        if path.endswith("/"):
            stack.append(entry["name"])
    return paths


def _tree() -> set[str]:
    """Every package (``orlcli/x/``) and module (``orlcli/x/y.py``) of orlcli."""
    names = {"orlcli/"}
    for path in PACKAGE.rglob("*"):
        relative = path.relative_to(ROOT).as_posix()
        if "__pycache__" in path.parts:
            continue
        if path.is_dir() and (path / "__init__.py").is_file():
            names.add(relative + "/")
        elif path.suffix == ".py" and path.name != "__init__.py":
            names.add(relative)
    return names


def test_the_map_names_each_package_and_module_once() -> None:
    paths = _map_paths()
    assert paths[0] == "orlcli/"
    assert len(paths) == len(set(paths)), sorted(p for p in paths if paths.count(p) > 1)


def test_every_name_on_the_map_exists() -> None:
    missing = sorted(p for p in _map_paths() if not (ROOT / p).exists())
    assert not missing, missing


def test_every_package_and_module_of_orlcli_is_on_the_map() -> None:
    absent = sorted(_tree() - set(_map_paths()))
    assert not absent, absent


# ----------------------------------------------------------------------------- the rules


def _modules(*packages: str) -> list[Path]:
    found = []
    for name in packages:
        found += sorted(p for p in (PACKAGE / name).rglob("*.py") if "__pycache__" not in p.parts)
    return found


def _top_level() -> list[Path]:
    return sorted(PACKAGE.glob("*.py"))


@cache
def _tree_of(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), str(path))


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at any depth of its code."""
    names = set()
    for node in ast.walk(_tree_of(path)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            assert node.level == 0, f"{path}: a relative import"
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _label(path: Path) -> str:
    return path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else path.name


def _broken(paths: list[Path], forbidden: tuple[str, ...]) -> list[str]:
    """``module: import`` for each import of ``forbidden`` (or below) the page does not allow."""
    hits = []
    for path in paths:
        inside = path.is_relative_to(PACKAGE)
        allowed = EXCEPTIONS.get(path.relative_to(PACKAGE).as_posix(), set()) if inside else set()
        for name in sorted(_imports(path)):
            if any(name == f or name.startswith(f + ".") for f in forbidden) and not any(
                name == a or name.startswith(a + ".") for a in allowed
            ):
                hits.append(f"{_label(path)}: {name}")
    return hits


def _opened(path: Path) -> list[str]:
    """``module:line: call(`` for each call in ``path`` that opens a file."""
    calls = []
    for node in ast.walk(_tree_of(path)):
        if isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
            if name in OPENERS:
                calls.append(f"{_label(path)}:{node.lineno}: {name}(")
    return calls


def test_engines_import_no_command_line_writer_report_terminal_or_figure() -> None:
    assert not _broken(_modules(*ENGINES), FRONT)


def test_engines_open_no_file() -> None:
    assert not [call for path in _modules(*ENGINES) for call in _opened(path)]


def test_layers_point_down() -> None:
    assert not _broken(_modules(*LOWER), ("orlcli.experiments",))
    assert not _broken(_top_level(), FRONT)
    assert not _broken(_modules("output"), ("orlcli.cli", "orlcli.report"))
    assert not _broken(_modules("report"), ("orlcli.cli",))


@pytest.mark.parametrize(("module", "names"), sorted(EXCEPTIONS.items()))
def test_each_exception_the_page_names_is_still_one(module: str, names: set[str]) -> None:
    """An exception the code no longer needs comes off the page and off ``EXCEPTIONS``."""
    assert names <= _imports(PACKAGE / module), f"{module} no longer imports {names}"
    assert f"`{module}`" in PAGE.read_text(encoding="utf-8")


def test_the_checks_see_imports_and_opens_inside_functions(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text(
        '"""A module that breaks both rules, out of sight in a function."""\n'
        "def f():\n"
        "    from orlcli.output.writers import write_result\n"
        "    import matplotlib.pyplot\n"
        "    return open('x').read(), Path('y').write_text('z')\n"
    )
    assert _broken([probe], FRONT) == [
        "probe.py: matplotlib.pyplot",
        "probe.py: orlcli.output.writers",
        "probe.py: orlcli.output.writers.write_result",
    ]
    assert sorted(_opened(probe)) == ["probe.py:5: open(", "probe.py:5: write_text("]
