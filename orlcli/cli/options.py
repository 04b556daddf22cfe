"""Option types and the option bundle every command shares, defined once.

Parsers accept the notation users type (``1e6`` for an integer) and reject
anything else with a message that says what the option accepts; range checks
live in the engines' config dataclasses, so the rules hold outside the CLI too.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer


def parse_count(text: object) -> int:
    """An integer written as ``1000000``, ``1e6`` or ``1_000_000``; not ``1.5``."""
    if isinstance(text, bool):
        raise typer.BadParameter(f"{text!r} is not a whole number")
    if isinstance(text, int):
        return text
    raw = str(text).strip().replace("_", "")
    try:
        return int(raw)
    except ValueError:
        pass
    try:
        value = float(raw)
    except ValueError:
        raise typer.BadParameter(f"{text!r} is not a whole number (e.g. 100000 or 1e5)") from None
    if not math.isfinite(value) or value != int(value):
        raise typer.BadParameter(f"{text!r} is not a whole number (e.g. 100000 or 1e5)")
    return int(value)


def parse_seed(text: object) -> int:
    """A seed: a whole number from 0 to 2^32 - 1."""
    value = parse_count(text)
    if not 0 <= value <= 2**32 - 1:
        raise typer.BadParameter(f"{text!r} is not a seed from 0 to 4294967295")
    return value


def _split(text: object) -> list[str]:
    parts = [p.strip() for p in str(text).split(",")]
    if not parts or any(p == "" for p in parts):
        raise typer.BadParameter(f"{text!r} is not a comma-separated list of numbers")
    return parts


def parse_count_list(text: object) -> list[int]:
    """``1,3,10`` or ``1e3,1e4`` -> a list of integers."""
    if isinstance(text, (list, tuple)):
        return [parse_count(t) for t in text]
    return [parse_count(p) for p in _split(text)]


def parse_float_list(text: object) -> list[float]:
    """``0.5,1,2`` -> a list of finite floats."""
    if isinstance(text, (list, tuple)):
        return [float(t) for t in text]
    values = []
    for part in _split(text):
        try:
            value = float(part)
        except ValueError:
            raise typer.BadParameter(f"{part!r} in {text!r} is not a number") from None
        if not math.isfinite(value):
            raise typer.BadParameter(f"{part!r} in {text!r} is not a finite number")
        values.append(value)
    return values


#: Longest path, and longest path component, that Linux file systems take.
MAX_PATH, MAX_NAME = 4096, 255


def parse_path(text: object) -> Path:
    """A non-empty path whose length and component lengths the file system can hold."""
    raw = str(text)
    if raw.strip() == "":
        raise typer.BadParameter("an empty path is not a directory (give e.g. runs/x)")
    if "\0" in raw:
        raise typer.BadParameter("a path cannot contain a NUL character")
    if len(raw.encode()) > MAX_PATH:
        raise typer.BadParameter(f"a path of at most {MAX_PATH} bytes")
    long = next((part for part in Path(raw).parts if len(part.encode()) > MAX_NAME), None)
    if long is not None:
        raise typer.BadParameter(f"path components of at most {MAX_NAME} bytes ({long[:20]}...)")
    return Path(raw)


def option(kind: Any, help: str, *flags: str, **extra: Any) -> Any:
    """The annotation of an option of type ``kind`` (``flags``: its spellings, if not the name)."""
    return Annotated[kind, typer.Option(*flags, help=help, **extra)]


def count_option(help: str, *flags: str, **extra: Any) -> Any:
    """An integer option that also takes ``1e6`` or ``1_000_000`` (``parse_count``)."""
    return option(int, help, *flags, parser=parse_count, **extra)


def unset_option(kind: Any, help: str, *flags: str, **extra: Any) -> Any:
    """An option that is None when not given (no default shown: the help says what happens)."""
    return option(kind | None, help, *flags, show_default=False, **extra)


def parsed(parse: Callable[[str], Any], text: str | None, flag: str) -> list:
    """``parse(text)`` ([] for None), its error naming the option ``flag`` (e.g. ``--m``)."""
    if text is None:
        return []
    try:
        return parse(text)
    except typer.BadParameter as error:
        raise typer.BadParameter(str(error), param_hint=f"'{flag}'") from None


OutOption = unset_option(
    Path,
    "Run directory (default runs/<command>-<timestamp>); must be new or empty.",
    "--out",
    parser=parse_path,
    metavar="<path>",
)
ForceOption = option(bool, "Allow a non-empty --out directory.", "--force")
JsonOption = option(bool, "Print summary.json to stdout and nothing else.", "--json")
QuietOption = option(bool, "No progress bars on stderr.", "--quiet", "-q")
PlotsOption = option(bool, "Write PNG figures (matplotlib).", "--plots/--no-plots")
ReportOption = option(
    bool,
    "At the end, write report.html, report.md and report.pdf into the run directory "
    "(as orl report DIR does).",
    "--report",
)
SeedOption = unset_option(
    int,
    "Seed for every random draw (0..2^32-1); drawn from the OS and recorded if omitted.",
    "--seed",
    parser=parse_seed,
)
WorkersOption = unset_option(
    int,
    "Worker processes (default: all cores; 1 runs serially); results do not depend on it.",
    "--workers",
    parser=parse_count,
)
ResumeOption = unset_option(
    Path,
    "Finish an interrupted run in DIR (same options), reusing its finished trials.",
    "--resume",
    parser=parse_path,
    metavar="<path>",
)


#: Longest wait a duration option takes: a day.
MAX_SECONDS = 86400


def parse_seconds(text: object) -> float:
    """A duration in seconds: a number > 0 and at most a day, e.g. ``30`` or ``2.5``."""
    try:
        value = float(str(text).strip())
    except ValueError:
        raise typer.BadParameter(f"{text!r} is not a number of seconds (e.g. 30)") from None
    if not 0 < value <= MAX_SECONDS:  # also refuses nan
        raise typer.BadParameter(f"{text!r} is not a number of seconds from 0 to {MAX_SECONDS}")
    return value


DaskOption = unset_option(
    str,
    'Run the trials on the Dask scheduler at tcp://HOST:PORT (pip install -e ".[dask]"); '
    "results equal a local run.",
    "--dask",
)
#: ``--dask-timeout``'s default, in seconds (``orlcli.parallel.DASK_WORKER_TIMEOUT_S``).
DASK_TIMEOUT_DEFAULT = 30.0
DaskTimeoutOption = option(
    float,
    "With --dask: seconds to wait for the scheduler to answer and for a worker to "
    "join it before giving up (exit 2).",
    "--dask-timeout",
    parser=parse_seconds,
)


def resolve_workers(workers: int | None) -> int:
    """``--workers``: all cores when omitted; 1 to ``orlcli.parallel.MAX_WORKERS``."""
    from orlcli.parallel import MAX_WORKERS, check_workers, default_workers

    if workers is None:
        return min(default_workers(), MAX_WORKERS)
    check_workers(workers)
    return workers


@dataclass(frozen=True)
class CommonOptions:
    """The options every command shares."""

    out: Path | None = None
    force: bool = False
    json: bool = False
    quiet: bool = False
    plots: bool = True
    seed: int | None = None
    report: bool = False


@dataclass(frozen=True)
class SweepOptions:
    """The options of every command that runs a sweep of trials: where and how its trials run."""

    workers: int | None = None
    dask: str | None = None
    dask_timeout: float = DASK_TIMEOUT_DEFAULT
    resume: Path | None = None


#: The shared options in the order ``--help`` lists them, after a command's own.
_COMMON = (
    ("seed", SeedOption, None),
    ("out", OutOption, None),
    ("force", ForceOption, False),
    ("json", JsonOption, False),
    ("quiet", QuietOption, False),
    ("plots", PlotsOption, True),
    ("report", ReportOption, False),
)
#: The sweep options, in their ``--help`` order, where a command declares ``sweep``.
_SWEEP = (
    ("workers", WorkersOption, None),
    ("dask", DaskOption, None),
    ("dask_timeout", DaskTimeoutOption, DASK_TIMEOUT_DEFAULT),
    ("resume", ResumeOption, None),
)


def common_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """Give ``command`` the shared options, delivered as one ``common: CommonOptions``.

    The options are declared once, here; Typer sees them appended to the command's own
    parameters, and the command receives them by keyword as ``common``. A command that
    declares a parameter ``sweep: SweepOptions = SweepOptions()`` gets ``--workers``,
    ``--dask``, ``--dask-timeout`` and ``--resume`` in its place, delivered as one
    ``SweepOptions``; one that declares a ``workers`` option of its own keeps it instead
    (still delivered in ``sweep``).
    """
    own = inspect.signature(command, eval_str=True)
    parameters = []
    for name, p in own.parameters.items():
        if name == "sweep":
            parameters += [
                inspect.Parameter(option, p.kind, default=default, annotation=hint)
                for option, hint, default in _SWEEP
                if option not in own.parameters
            ]
        elif name != "common":
            parameters.append(p)
    shared = [
        inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=hint)
        for name, hint, default in _COMMON
    ]
    sweeps = "sweep" in own.parameters

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if kwargs.get("resume") is not None:
            kwargs = recorded_options(kwargs["resume"], kwargs)
        common = CommonOptions(**{name: kwargs.pop(name) for name, _, _ in _COMMON})
        if sweeps:
            kwargs["sweep"] = SweepOptions(**{name: kwargs.pop(name) for name, _, _ in _SWEEP})
        return command(*args, common=common, **kwargs)

    wrapper.__signature__ = own.replace(parameters=[*parameters, *shared])  # type: ignore[attr-defined]
    wrapper.__annotations__ = {p.name: p.annotation for p in [*parameters, *shared]}
    return wrapper


#: Options that say how or where a run goes, not what it computes: never taken from the
#: interrupted run, and free to differ from it (the seed is checked on its own).
RUN_OPTIONS = frozenset(
    {
        "resume",
        "out",
        "force",
        "json",
        "quiet",
        "plots",
        "report",
        "workers",
        "dask",
        "dask_timeout",
        "seed",
        "ctx",
    }
)
#: The arguments of the command being run (after its name), for the trial log's header.
_INVOCATION: list[list[str]] = []


def record_invocation(arguments: list[str]) -> None:
    """Remember the command line of this run (``OrlGroup`` calls it before parsing)."""
    _INVOCATION[:] = [list(arguments)]


def invocation() -> list[str]:
    return list(_INVOCATION[0]) if _INVOCATION else []


def recorded_options(directory: Path, given: dict[str, Any]) -> dict[str, Any]:
    """``given`` with every option not typed now taken from the interrupted run in ``directory``.

    An option typed now that differs from the interrupted run's value is refused, naming
    each such option with both values.
    """
    try:  # typer >= 0.20 vendors click, with a context stack of its own
        from typer._click.globals import get_current_context
    except ImportError:
        from click import get_current_context

    from orlcli.errors import ConfigError
    from orlcli.output.trial_log import LOG_NAME, read_log

    try:
        header, _ = read_log(Path(directory) / LOG_NAME)
    except ConfigError:
        return given  # run_seed refuses the directory with the precise reason
    arguments = header.get("arguments") if isinstance(header, dict) else None
    if not isinstance(arguments, list) or not all(isinstance(a, str) for a in arguments):
        return given
    ctx = get_current_context()
    try:
        recorded = ctx.command.make_context(ctx.info_name, list(arguments), parent=ctx.parent)
    except Exception:  # the log's arguments no longer parse: the config check decides
        return given
    merged = dict(given)
    differing = []
    for name, value in given.items():
        if name in RUN_OPTIONS or name not in recorded.params:
            continue
        source = getattr(ctx.get_parameter_source(name), "name", "DEFAULT")
        if source in ("DEFAULT", "DEFAULT_MAP"):
            merged[name] = recorded.params[name]
        elif value != recorded.params[name]:
            option = "--" + name.replace("_", "-")
            differing.append(
                f"{option} {_shown(value)} (the run used {_shown(recorded.params[name])})"
            )
    if differing:
        raise ConfigError(
            "resume", "the options of the interrupted run, or none", "; ".join(differing)
        )
    return merged


def _shown(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ",".join(map(str, value)) if value else "(none)"
    return "(default)" if value is None else str(getattr(value, "value", value))
