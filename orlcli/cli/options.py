"""Option types and the option bundle every command shares, defined once.

Parsers accept the notation users type (``1e6`` for an integer) and reject
anything else with a message that says what the option accepts; range checks
live in the engines' config dataclasses, so the rules hold outside the CLI too.
"""

from __future__ import annotations

import enum
import functools
import inspect
import math
import typing
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any, TypeAlias

import typer
from typer.models import OptionInfo

from orlcli.errors import ConfigError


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


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the candidate closest to ``word`` (difflib), else ``""``."""
    import difflib

    close = difflib.get_close_matches(word, list(candidates), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def long_flag(param: Any) -> str:
    """The long spelling of a click parameter: ``--quiet`` for ``--quiet/-q``."""
    opts = list(getattr(param, "opts", None) or [])
    return next((o for o in opts if o.startswith("--")), opts[0] if opts else "the value")


class ChoiceError(typer.BadParameter):
    """A value outside an option's choices, e.g. ``--start accepts random, fixed (got 'randm';
    did you mean 'random'?)``: the one-line style of ``ConfigError``, with a did-you-mean."""

    def __init__(self, choices: Iterable[str], got: str, flag: str | None = None) -> None:
        self.choices = tuple(choices)
        self.got = got
        self.flag = flag
        super().__init__(self.detail(), param_hint=flag)

    def detail(self) -> str:
        """The message without the option: ``accepts a, b (got 'x'; did you mean 'a'?)``."""
        hint = did_you_mean(self.got, self.choices) if self.got else ""
        return f"accepts {', '.join(self.choices)} (got {self.got!r}{hint})"

    def format_message(self) -> str:
        return f"{self.flag or long_flag(self.param)} {self.detail()}"


def _choice_values(kind: Any) -> tuple[tuple[str, ...], Callable[[str], Any]]:
    """The choices of a Literal, an Enum or a tuple of names, and the conversion of one."""
    if typing.get_origin(kind) is typing.Literal:
        return tuple(str(v) for v in typing.get_args(kind)), str
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        return tuple(str(m.value) for m in kind), kind
    return tuple(kind), str


def choice(kind: Any) -> Callable[[object], Any]:
    """A parser of one of ``kind``'s values (a ``Literal``, an ``Enum`` or a tuple of names).

    Give it as ``parser=`` to an option annotated with the Literal or Enum, which keeps
    the help's ``<a|b>`` and shell completion; a value outside is a ``ChoiceError``.
    """
    names, convert = _choice_values(kind)

    def parse(value: object) -> Any:
        text = str(value.value if isinstance(value, enum.Enum) else value)
        if text not in names:
            raise ChoiceError(names, text)
        return convert(text)

    return parse


def choice_list(names: Iterable[str]) -> Callable[[object], str]:
    """A parser of a comma-separated list of ``names`` (any case): the list, lower-cased."""
    names = tuple(names)

    def parse(value: object) -> str:
        parts = [p.strip().lower() for p in str(value).split(",")]
        for part in parts:
            if part not in names:
                raise ChoiceError(names, part)
        return ",".join(parts)

    return parse


def opt(help: str, *flags: str, **extra: Any) -> OptionInfo:
    """The ``typer.Option`` of an option (``flags``: its spellings, if not the name).

    It goes in the parameter's ``Annotated[type, ...]``, so a type checker reads the type.
    """
    return typer.Option(*flags, help=help, **extra)


def count_opt(help: str, *flags: str, **extra: Any) -> OptionInfo:
    """``opt`` of an integer option that also takes ``1e6`` or ``1_000_000`` (``parse_count``)."""
    return opt(help, *flags, parser=parse_count, **extra)


def unset_opt(help: str, *flags: str, **extra: Any) -> OptionInfo:
    """``opt`` of an option that is None when not given: no default shown, the help says."""
    return opt(help, *flags, show_default=False, **extra)


def parsed(parse: Callable[[str], Any], text: str | None, flag: str) -> list[Any]:
    """``parse(text)`` ([] for None), its error naming the option ``flag`` (e.g. ``--m``)."""
    if text is None:
        return []
    try:
        return parse(text)
    except typer.BadParameter as error:
        raise typer.BadParameter(str(error), param_hint=f"'{flag}'") from None


OutOption: TypeAlias = Annotated[
    Path | None,
    unset_opt(
        "Run directory (default runs/<command>-<timestamp>); must be new or empty.",
        "--out",
        parser=parse_path,
        metavar="<path>",
    ),
]
ForceOption: TypeAlias = Annotated[bool, opt("Allow a non-empty --out directory.", "--force")]
JsonOption: TypeAlias = Annotated[
    bool, opt("Print summary.json to stdout and nothing else.", "--json")
]
QuietOption: TypeAlias = Annotated[bool, opt("No progress bars on stderr.", "--quiet", "-q")]
PlotsOption: TypeAlias = Annotated[
    bool, opt("Write PNG figures (matplotlib).", "--plots/--no-plots")
]
ReportOption: TypeAlias = Annotated[
    bool,
    opt(
        "At the end, write report.html, report.md and report.pdf into the run directory "
        "(as orl report DIR does).",
        "--report",
    ),
]
SeedOption: TypeAlias = Annotated[
    int | None,
    unset_opt(
        "Seed for every random draw (0..2^32-1); drawn from the OS and recorded if omitted.",
        "--seed",
        parser=parse_seed,
    ),
]
WorkersOption: TypeAlias = Annotated[
    int | None,
    unset_opt(
        "Worker processes (default: all cores; 1 runs serially); results do not depend on it.",
        "--workers",
        parser=parse_count,
    ),
]
ResumeOption: TypeAlias = Annotated[
    Path | None,
    unset_opt(
        "Finish an interrupted run in DIR (same options), reusing its finished trials.",
        "--resume",
        parser=parse_path,
        metavar="<path>",
    ),
]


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


DaskOption: TypeAlias = Annotated[
    str | None,
    unset_opt(
        'Run the trials on the Dask scheduler at tcp://HOST:PORT (pip install -e ".[dask]"); '
        "results equal a local run.",
        "--dask",
    ),
]
#: ``--dask-timeout``'s default, in seconds (``orlcli.parallel.DASK_WORKER_TIMEOUT_S``).
DASK_TIMEOUT_DEFAULT = 30.0
DaskTimeoutOption: TypeAlias = Annotated[
    float,
    opt(
        "With --dask: seconds to wait for the scheduler to answer and for a worker to "
        "join it before giving up (exit 2), and, while the trials run, how long the cluster "
        "may have no worker before the run stops (exit 1; --resume continues it).",
        "--dask-timeout",
        parser=parse_seconds,
    ),
]


# ----------------------------------------------------------------------------- --config

#: Largest ``--config`` file read: a config file is a few lines; this bounds a mistake.
MAX_CONFIG_BYTES = 1 << 20
#: What no config file sets: the file itself, and help.
NOT_IN_CONFIG = frozenset({"config", "help"})
#: What ``os.stat`` calls the file types a config file is not.
_FILE_KINDS = (
    ("S_ISDIR", "a directory"),
    ("S_ISCHR", "a character device"),
    ("S_ISBLK", "a block device"),
    ("S_ISFIFO", "a FIFO"),
    ("S_ISSOCK", "a socket"),
)


class ConfigFileError(ConfigError):
    """Bad ``--config`` content: one line naming the file and, for a key, the key (exit 2)."""

    def __init__(self, path: object, text: str) -> None:
        self.path = str(path)
        self.text = text
        super().__init__("config", text)

    def message(self) -> str:
        return f"--config {self.path}: {self.text}"

    def __str__(self) -> str:
        return self.message()


@dataclass(frozen=True, eq=False)
class ConfigFile:
    """A ``--config`` file: its path as given, its SHA-256 and the options it gives.

    ``values`` maps each key, spelled as its option without dashes (``test-episodes``),
    to the file's value; ``set`` and ``overridden`` split those keys into the ones the
    run took from the file and the ones the command line overrode.
    """

    path: str
    sha256: str
    values: dict[str, Any]
    names: dict[str, str]  # key -> the parameter's name (``test_episodes``)
    set: tuple[str, ...] = ()
    overridden: tuple[str, ...] = ()

    def applied(self, ctx: typer.Context) -> ConfigFile:
        """This file, with ``set`` and ``overridden`` read off ``ctx``'s parameter sources."""
        taken = [k for k, name in self.names.items() if _source(ctx, name) == "DEFAULT_MAP"]
        others = tuple(k for k in self.names if k not in taken)
        return replace(self, set=tuple(taken), overridden=others)

    def record(self) -> dict[str, Any]:
        """The ``config_file`` entry of summary.json."""
        return {
            "path": self.path,
            "sha256": self.sha256,
            "set": {k: self.values[k] for k in self.set},
            "overridden": list(self.overridden),
        }


def _source(ctx: typer.Context, name: str) -> str:
    # compared by name: typer ships its own copy of click, whose ParameterSource this is
    return getattr(ctx.get_parameter_source(name), "name", "DEFAULT")


def _read_bounded(path: Path) -> bytes:
    """The bytes of the regular file ``path``, refused unless at most ``MAX_CONFIG_BYTES``."""
    import os
    import stat

    accepts = "a TOML file of at most 1 MiB"

    def refuse(why: str) -> ConfigError:
        return ConfigError("config", accepts, f"{path}: {why}")

    def kind(mode: int) -> str | None:
        return next((what for test, what in _FILE_KINDS if getattr(stat, test)(mode)), None)

    try:  # stat first: a FIFO or a device is refused without being opened
        info = os.stat(path)
    except FileNotFoundError:
        raise refuse("no such file") from None
    except OSError as error:
        raise refuse(error.strerror or type(error).__name__) from None
    if not stat.S_ISREG(info.st_mode):
        raise refuse(kind(info.st_mode) or "not a regular file")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError as error:
        raise refuse(error.strerror or type(error).__name__) from None
    try:
        info = os.fstat(fd)  # the file opened, should it have changed since the stat
        if not stat.S_ISREG(info.st_mode):
            raise refuse(kind(info.st_mode) or "not a regular file")
        if info.st_size > MAX_CONFIG_BYTES:
            raise refuse(f"{info.st_size} bytes")
        chunks, size = [], 0
        while size <= MAX_CONFIG_BYTES:
            chunk = os.read(fd, MAX_CONFIG_BYTES + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > MAX_CONFIG_BYTES:
            raise refuse("more than 1 MiB")
        return b"".join(chunks)
    finally:
        os.close(fd)


def config_keys(command: Any) -> dict[str, Any]:
    """The keys a config file of ``command`` may hold (long option names without dashes)."""
    keys = {}
    for param in command.params:
        if param.name in NOT_IN_CONFIG or type(param).__name__.endswith("Argument"):
            continue
        for opt in param.opts:
            if opt.startswith("--"):
                keys[opt[2:]] = param
    return keys


def _annotation(param: Any) -> Any:
    """The type a Typer option converts its value to (None if this Typer does not say)."""
    return getattr(getattr(param, "type_descriptor", None), "annotation", None)


def _kind(param: Any) -> str:
    """What an option takes, in words, for an error about a config-file value."""
    if getattr(param, "is_flag", False):
        return "true or false"
    if getattr(param, "multiple", False):
        return f"an array with one item per {long_flag(param)}"
    annotation = _annotation(param)
    if typing.get_origin(annotation) is typing.Literal or (
        isinstance(annotation, type) and issubclass(annotation, enum.Enum)
    ):
        return "one of " + ", ".join(_choice_values(annotation)[0])
    names = {
        int: "a whole number",
        float: "a number",
        str: "a string, or an array for a comma-separated list",
        Path: "a path",
    }
    return names.get(annotation, "a value")


def _toml_shown(value: Any) -> str:
    """A TOML value as the user wrote it, roughly: ``true``, ``'x'``, ``[1, 2]``, a table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "[" + ", ".join(map(_toml_shown, value)) + "]"
    return repr(value) if isinstance(value, (str, int, float)) else f"a {type(value).__name__}"


def _plain(value: Any) -> Any:
    """A TOML value as JSON can hold it (a non-finite float as its text)."""
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def _token(value: Any, key: str, param: Any, path: Path) -> Any:
    """The value a config-file ``value`` gives ``param``, as its command-line parsing takes it.

    Numbers and strings as they are; an array, for a string option (those that take a
    comma-separated list), joined with commas; for a repeatable option (``--variant``,
    ``--slice``), one item per repetition, each an array joined with commas; for a flag,
    true or false.
    """

    def wrong() -> ConfigFileError:
        return ConfigFileError(
            path, f"key {key!r} accepts {_kind(param)} (got {_toml_shown(value)})"
        )

    def item(v: Any, nested: bool) -> str:
        if isinstance(v, list) and nested:
            return ",".join(item(x, False) for x in v)
        if isinstance(v, bool) or not isinstance(v, (str, int, float)):
            raise wrong()
        return str(v)

    if getattr(param, "is_flag", False):
        if not isinstance(value, bool):
            raise wrong()
        return value
    if getattr(param, "multiple", False):
        return [item(v, True) for v in (value if isinstance(value, list) else [value])]
    if isinstance(value, list):
        if _annotation(param) not in (str, None):
            raise wrong()
        return ",".join(item(v, False) for v in value)
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise wrong()
    return value


def _checked(ctx: typer.Context, param: Any, key: str, token: Any, value: Any, path: Path) -> None:
    """Refuse ``token`` unless ``param`` parses it, naming the key (its checks run again later)."""
    try:
        param.process_value(ctx, token)
    except ChoiceError as error:
        raise ConfigFileError(path, f"key {key!r} {error.detail()}") from None
    except typer.BadParameter as error:
        cause = type(error.__cause__).__name__
        if cause == "ValidationError":  # the type's own wording, not ours: say what it takes
            text = f"key {key!r} accepts {_kind(param)} (got {_toml_shown(value)})"
        else:
            text = f"key {key!r}: {error.message}"
        raise ConfigFileError(path, text) from None


def load_config(ctx: typer.Context, path: Path) -> ConfigFile:
    """Read the TOML file ``path`` into option defaults of ``ctx``'s command (see docs/config.md).

    The file holds one command's options as top-level keys, spelled as the option without
    its dashes, with ``-`` or ``_`` (``test-episodes`` or ``test_episodes``). Every key
    and value is checked here, so a bad file fails before anything runs.
    """
    import hashlib
    import tomllib

    data = _read_bounded(path)
    try:
        table = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigFileError(path, "not UTF-8 text, as TOML must be") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigFileError(path, f"not valid TOML: {error}") from None
    except RecursionError:
        raise ConfigFileError(path, "not valid TOML: nested too deeply") from None
    except ValueError:  # what tomllib does not wrap: an integer of thousands of digits
        raise ConfigFileError(path, "not valid TOML: a number too long to read") from None
    command = f"orl {ctx.info_name}"
    keys = config_keys(ctx.command)
    values: dict[str, Any] = {}
    names: dict[str, str] = {}
    defaults: dict[str, Any] = {}
    for key, value in table.items():
        canonical = key.replace("_", "-")
        if isinstance(value, dict):
            text = f"{key!r} is a table; the keys of a config file are {command}'s options"
            raise ConfigFileError(path, text + ", at the top level")
        param = keys.get(canonical)
        if canonical in NOT_IN_CONFIG:
            raise ConfigFileError(path, f"key {key!r}: --{canonical} is not set by a config file")
        if param is None:
            hint = did_you_mean(canonical, keys) or f"; see {command} --help"
            raise ConfigFileError(
                path, f"unknown key {key!r} ({command} has no --{canonical}{hint})"
            )
        if canonical in values:
            raise ConfigFileError(path, f"key {key!r} repeats --{canonical}")
        token = _token(value, key, param, path)
        _checked(ctx, param, key, token, value, path)
        values[canonical], names[canonical], defaults[param.name] = _plain(value), param.name, token
    sha256 = hashlib.sha256(data).hexdigest()
    ctx.default_map = {**(ctx.default_map or {}), **defaults}
    return ConfigFile(str(path), sha256, values, names)


def read_config_option(ctx: typer.Context, param: typer.CallbackParam, value: Any) -> Any:
    """``--config``'s callback: it runs first (eager) and sets the other options' defaults."""
    if value is None or ctx.resilient_parsing:  # shell completion reads no files
        return None
    return load_config(ctx, Path(value))


#: A ``ConfigFile``: the callback (``read_config_option``) reads the path given into one.
ConfigOption: TypeAlias = Annotated[
    ConfigFile | None,
    unset_opt(
        "Take option defaults from this TOML file: one top-level key per option, named "
        "without its dashes (docs/config.md); options on the command line override it.",
        "--config",
        parser=parse_path,
        metavar="<file>",
        is_eager=True,
        callback=read_config_option,
    ),
]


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
    config: ConfigFile | None = None  # --config: the file, and the options it set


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
    ("config", ConfigOption, None),
)
#: The sweep options, in their ``--help`` order, where a command declares ``sweep``.
_SWEEP = (
    ("workers", WorkersOption, None),
    ("dask", DaskOption, None),
    ("dask_timeout", DaskTimeoutOption, DASK_TIMEOUT_DEFAULT),
    ("resume", ResumeOption, None),
)


#: The name of the context parameter ``common_options`` adds to a command without one.
_CONTEXT = "orl_context"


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
    # Typer hands the click context to the parameter annotated typer.Context: the command's
    # own, or one added here that the command does not see.
    context = next((n for n, p in own.parameters.items() if p.annotation is typer.Context), None)
    if context is None:
        shared.append(
            inspect.Parameter(_CONTEXT, inspect.Parameter.KEYWORD_ONLY, annotation=typer.Context)
        )

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        ctx = kwargs[context] if context is not None else kwargs.pop(_CONTEXT)
        if kwargs.get("resume") is not None:
            kwargs = recorded_options(ctx, kwargs["resume"], kwargs)
        if kwargs.get("config") is not None:
            kwargs["config"] = kwargs["config"].applied(ctx)
        common = CommonOptions(**{name: kwargs.pop(name) for name, _, _ in _COMMON})
        if sweeps:
            kwargs["sweep"] = SweepOptions(**{name: kwargs.pop(name) for name, _, _ in _SWEEP})
        return command(*args, common=common, **kwargs)

    # inspect.signature, and so Typer, reads __signature__, which typeshed gives no function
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
        "config",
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


def recorded_options(ctx: typer.Context, directory: Path, given: dict[str, Any]) -> dict[str, Any]:
    """``given`` with every option not typed now (in ``ctx``, the click context of the command
    being run) taken from the interrupted run in ``directory``.

    An option typed now that differs from the interrupted run's value is refused, naming
    each such option with both values.
    """
    from orlcli.output.trial_log import LOG_NAME, read_log

    try:
        header, _ = read_log(Path(directory) / LOG_NAME)
    except ConfigError:
        return given  # run_seed refuses the directory with the precise reason
    arguments = header.get("arguments") if isinstance(header, dict) else None
    if not isinstance(arguments, list) or not all(isinstance(a, str) for a in arguments):
        return given
    try:
        recorded = ctx.command.make_context(ctx.info_name, list(arguments), parent=ctx.parent)
    except Exception:  # the log's arguments no longer parse: the config check decides
        return given
    merged = dict(given)
    differing = []
    for name, value in given.items():
        if name in RUN_OPTIONS or name not in recorded.params:
            continue
        if _source(ctx, name) == "DEFAULT":  # a --config value counts as typed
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
