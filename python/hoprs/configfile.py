"""TOML configuration files: the settings of a run as a text file a researcher can keep beside the results.

A file has one table per settings dataclass and one for the run::

    [limits]     the fields of hoprs.Limits (the robot's limits; ``leg = []`` is no leg limit)
    [robot]      the fields of hoprs.Robot (its Limits is the [limits] table), or ``mjcf = "robot.xml"``
    [problem]    the fields of hoprs.Problem (its Robot is the [robot] table)
    [swarm]      the fields of hoprs.Swarm
    [run]        seed, out, and the keyword arguments of hoprs.optimize() that a file can hold

The mapping is read off ``dataclasses.fields`` and ``inspect.signature(optimize)``, so a field or keyword
added to the package is a key of the file without this module changing. A missing table or key keeps the
default; ``None`` (unset) is a missing key, since TOML has no null, except where the default is not
``None`` (a limit that is on unless switched off): there ``None`` is the empty array ``[]``. Unknown tables
or keys, wrong types and out-of-range values raise :class:`ConfigError` naming the file, the table and the
key.

``mjcf = "robot.xml"`` in ``[robot]`` reads the robot from an MJCF file (:meth:`hoprs.Robot.from_mjcf`; the
path relative to the configuration file), with ``hip_joint`` and ``leg_joint`` naming its joints; the table
then holds only these and ``momentum``. The joints' ranges are the limits' ``hip`` and ``leg``; a key given in
``[limits]`` overrides them.

Files are written by hand (:func:`dumps`): the tables are flat (an inner settings class is a table of its own),
and reading needs only the standard library's ``tomllib``.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import re
import sys
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from ._hoprs import __version__
from .config import Problem, Robot, Swarm, two_joint_from_mjcf
from .planning import optimize

__all__ = ["Config", "ConfigError", "dumps", "load", "loads", "run_options"]

# Keywords of optimize() that a file cannot hold: a function is not a value of TOML.
_NOT_IN_FILES = frozenset({"problem", "swarm", "callback"})


class ConfigError(ValueError):
    """A configuration file that cannot be used; the message names the file, the table and the key."""


class RunTable:
    """The ``run`` table of a problem file, ``{"seed": ..., "out": ..., keyword: value}``, as a run needs it."""

    run: Mapping[str, Any]

    @property
    def seed(self) -> int:
        """The search's seed (0 unless the file says otherwise)."""
        return int(self.run.get("seed", 0))

    @property
    def out(self) -> Path | None:
        """The output folder, or None when the file names none."""
        out = self.run.get("out")
        return None if out is None else Path(out)

    def optimize_kwargs(self) -> dict[str, Any]:
        """The ``run`` table as keyword arguments of :func:`hoprs.optimize` (everything but ``out``)."""
        return {k: v for k, v in self.run.items() if k != "out"}


@dataclasses.dataclass(frozen=True)
class Config(RunTable):
    """The settings of one run: the problem, the swarm, and the ``run`` table (``seed``, ``out`` and any
    keyword of :func:`hoprs.optimize` listed by :func:`run_options`)."""

    problem: Problem = dataclasses.field(default_factory=Problem)
    swarm: Swarm = dataclasses.field(default_factory=Swarm)
    run: Mapping[str, Any] = dataclasses.field(default_factory=lambda: {"seed": 0})


def run_options() -> dict[str, tuple[Any, Any]]:
    """The keys of the ``[run]`` table: name -> (type hint, default). ``out`` is the output folder; the rest
    are the keyword arguments of :func:`hoprs.optimize` whose values a file can hold."""
    hints = typing.get_type_hints(optimize)
    options: dict[str, tuple[Any, Any]] = {}
    for name, parameter in inspect.signature(optimize).parameters.items():
        if name in _NOT_IN_FILES or parameter.kind not in (parameter.KEYWORD_ONLY, parameter.POSITIONAL_OR_KEYWORD):
            continue
        options[name] = (hints.get(name, Any), parameter.default)
    options["out"] = (str, None)
    return options


def _tables(config_type: type[Config] = Config) -> dict[str, tuple[Any, str | None]]:
    """Every dataclass table of a file, inner tables first: name -> (class, the table that holds it or None)."""
    tables: dict[str, tuple[Any, str | None]] = {}

    def visit(name: str, cls: Any, parent: str | None) -> None:
        for inner, hint in typing.get_type_hints(cls).items():
            # A generic field (Problem.robot) is read as its default, the two-joint robot: a tree's file is
            # hoprs.tree_config's.
            hint = getattr(hint, "__default__", hint) if isinstance(hint, TypeVar) else hint
            if dataclasses.is_dataclass(hint):
                visit(inner, hint, name)
        tables[name] = (cls, parent)

    for top in dataclasses.fields(config_type):
        cls = typing.get_type_hints(config_type)[top.name]
        if dataclasses.is_dataclass(cls):
            visit(top.name, cls, None)
    return tables


# A file's problem is the two-joint robot's: its states have three values and its controls two (the fields'
# own hints, shared with a planar tree's problem, say any number).
_FILE_HINTS: dict[type[Any], dict[str, Any]] = {
    Problem: {
        "start": tuple[float, float, float],
        "target": tuple[float, float, float],
        "start_controls": tuple[float, float],
    }
}


class _WrongType(Exception):
    pass


def _kind(value: Any) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a float", str: "a string", list: "an array"}
    return names.get(type(value), "a table" if isinstance(value, dict) else type(value).__name__)


def _coerce(value: Any, hint: Any) -> Any:
    """``value`` (as tomllib reads it) converted to the type ``hint``, or :class:`_WrongType`."""
    origin = typing.get_origin(hint)
    if hint is Any:
        return value
    if origin is typing.Union or origin is types.UnionType:
        if value == [] and type(None) in typing.get_args(hint):
            return None
        for arm in typing.get_args(hint):
            if arm is not type(None):
                try:
                    return _coerce(value, arm)
                except _WrongType:
                    pass
        raise _WrongType(" or ".join(_describe(a) for a in typing.get_args(hint) if a is not type(None)))
    if origin is typing.Literal:
        if value in typing.get_args(hint) and isinstance(value, (str, int, bool)):
            return value
        raise _WrongType("one of " + ", ".join(json.dumps(a) for a in typing.get_args(hint)))
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, list):
            raise _WrongType(_describe(hint))
        items = [args[0]] * len(value) if len(args) == 2 and args[1] is Ellipsis else list(args)
        if len(items) != len(value):
            raise _WrongType(_describe(hint))
        return tuple(_coerce(v, h) for v, h in zip(value, items, strict=True))
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if hint in (int, bool, str) and type(value) is hint:
        return value
    if hint in (float, int, bool, str):
        raise _WrongType(_describe(hint))
    return value


def _describe(hint: Any) -> str:
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"an array of {_describe(args[0])[2:]}s"
        return f"an array of {len(args)} {_describe(args[0]).split(' ', 1)[1]}s"
    names = {float: "a float", int: "an integer", bool: "a boolean", str: "a string"}
    return names.get(hint, str(hint))


def _build(cls: type[Any], table: Mapping[str, Any], nested: Mapping[str, Any], where: str) -> Any:
    """``cls(**table)`` with every key checked; ``nested`` holds the already built dataclass fields."""
    hints = typing.get_type_hints(cls) | _FILE_HINTS.get(cls, {})
    kwargs: dict[str, Any] = dict(nested)
    for key, value in table.items():
        if key in nested:
            raise ConfigError(f"{where} {key}: {key} is its own table [{key}], not a key of this one")
        if key not in hints:
            allowed = ", ".join(f.name for f in dataclasses.fields(cls) if f.name not in nested)
            raise ConfigError(f"{where} {key}: unknown key (allowed: {allowed})")
        try:
            kwargs[key] = _coerce(value, hints[key])
        except _WrongType as e:
            raise ConfigError(f"{where} {key}: expected {e}, got {_kind(value)} ({_toml(value)})") from None
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as e:
        named = re.match(rf"{cls.__name__}\.(\w+)", str(e))
        raise ConfigError(f"{where} {named.group(1) + ': ' if named else ''}{e}") from None


def _read_run(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    options = run_options()
    run: dict[str, Any] = {}
    for key, value in table.items():
        if key not in options:
            raise ConfigError(f"{where} {key}: unknown key (allowed: {', '.join(options)})")
        hint, default = options[key]
        if hint is Any and default is not None and default is not inspect.Parameter.empty:
            hint = type(default)
        try:
            run[key] = _coerce(value, hint)
        except _WrongType as e:
            raise ConfigError(f"{where} {key}: expected {e}, got {_kind(value)} ({_toml(value)})") from None
    seed = run.get("seed", 0)
    if not 0 <= seed < 2**64:
        raise ConfigError(f"{where} seed: must be in [0, 2^64 - 1], got {seed}")
    run.setdefault("seed", 0)
    return run


#: The keys of a [robot] table that reads its robot from an MJCF file.
_MJCF_KEYS = ("mjcf", "hip_joint", "leg_joint", "momentum")


def _robot_from_mjcf(
    table: Mapping[str, Any], limits: Any, explicit: Mapping[str, Any], folder: Path, where: str
) -> Any:
    """The robot of a [robot] table with ``mjcf``: read from the file, with its ``momentum`` and the keys of the
    [limits] table given explicitly (``explicit``, taken from the built ``limits``)."""
    for key, value in table.items():
        if key not in _MJCF_KEYS:
            raise ConfigError(
                f"{where} {key}: comes from the MJCF file with mjcf = ...; the table holds only {', '.join(_MJCF_KEYS)}"
            )
        if key != "momentum" and not isinstance(value, str):
            raise ConfigError(f"{where} {key}: expected a string, got {_kind(value)} ({_toml(value)})")
    path = Path(table["mjcf"])
    path = path if path.is_absolute() else folder / path
    try:
        robot = two_joint_from_mjcf(path, hip=table.get("hip_joint"), leg=table.get("leg_joint"))
    except FileNotFoundError:
        raise ConfigError(f"{where} mjcf: no such file {path}") from None
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{where} mjcf: {path}: {e}") from None
    changes: dict[str, Any] = {}
    if "momentum" in table:
        try:
            changes["momentum"] = _coerce(table["momentum"], float)
        except _WrongType as e:
            value = table["momentum"]
            raise ConfigError(f"{where} momentum: expected {e}, got {_kind(value)} ({_toml(value)})") from None
    if explicit:
        changes["limits"] = dataclasses.replace(robot.limits, **{k: getattr(limits, k) for k in explicit})
    return dataclasses.replace(robot, **changes) if changes else robot


def loads(text: str, source: str = "<string>", *, folder: str | Path | None = None) -> Config:
    """Reads a configuration from TOML ``text``; ``source`` names it in error messages, and a relative
    ``mjcf`` path is taken from ``folder`` (default: the current folder)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        try:
            import tomli as tomllib
        except ModuleNotFoundError:
            raise ConfigError("reading configuration files on Python 3.10 needs tomli: pip install tomli") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{source}: not valid TOML: {e}") from None
    tables = _tables()
    for name, value in data.items():
        if name != "run" and name not in tables:
            raise ConfigError(f"{source}: unknown table [{name}] (allowed: {', '.join([*tables, 'run'])})")
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: {name} must be a table [{name}], got {_kind(value)}")
    built: dict[str, Any] = {}
    for name, (cls, _) in tables.items():
        nested = {n: built[n] for n, (_, parent) in tables.items() if parent == name}
        table = data.get(name, {})
        if cls is Robot and "mjcf" in table:
            explicit = data.get("limits", {})
            base = Path(folder) if folder is not None else Path()
            built[name] = _robot_from_mjcf(table, built["limits"], explicit, base, f"{source}: [{name}]")
        else:
            built[name] = _build(cls, table, nested, f"{source}: [{name}]")
    run = _read_run(data.get("run", {}), f"{source}: [run]")
    return Config(**{f.name: built[f.name] for f in dataclasses.fields(Config) if f.name in built}, run=run)


def load(path: str | Path) -> Config:
    """Reads the configuration file ``path``; a relative ``out`` or ``mjcf`` is taken relative to the file's
    folder."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror or e}") from None
    config = loads(text, str(path), folder=path.parent)
    if config.out is not None and not config.out.is_absolute():
        config = dataclasses.replace(config, run={**config.run, "out": str(path.parent / config.out)})
    return config


def _toml(value: Any) -> str:
    """``value`` as a TOML value; floats are written with ``repr``, which reads back to the same double."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return ("-inf" if value < 0 else "inf") if math.isinf(value) else "nan" if math.isnan(value) else repr(value)
    if isinstance(value, (str, Path)):
        return json.dumps(str(value))
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _table(name: str, pairs: Mapping[str, Any], defaults: Mapping[str, Any] | None = None) -> list[str]:
    lines = [f"[{name}]"]
    for key, value in pairs.items():
        if value is None:
            switched_off = defaults is not None and defaults.get(key) is not None
            lines.append(f"{key} = []" if switched_off else f"# {key} is unset")
        else:
            lines.append(f"{key} = {_toml(value)}")
    return [*lines, ""]


def dumps(config: Config | None = None, *, header: str | None = None) -> str:
    """``config`` (the paper's Sec. 5 experiment by default) as the text of a TOML file that :func:`loads`
    reads back to an equal :class:`Config`."""
    config = Config() if config is None else config
    header = header or f"hoprs {__version__} configuration (see hoprs.Robot, hoprs.Problem, hoprs.Swarm)"
    lines = [f"# {line}" for line in header.splitlines()] + [""]
    values: dict[str, Any] = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}
    tables = _tables()

    def resolve(name: str) -> Any:
        parent = tables[name][1]
        return values[name] if parent is None else getattr(resolve(parent), name)

    for name in tables:
        obj = resolve(name)
        own = {
            f.name: getattr(obj, f.name)
            for f in dataclasses.fields(obj)
            if not dataclasses.is_dataclass(getattr(obj, f.name))
        }
        lines += _table(name, own, {f.name: getattr(type(obj)(), f.name) for f in dataclasses.fields(obj)})
    # Every option, in the order of optimize()'s signature: a file pins the defaults of its time.
    run = {
        name: config.run.get(name, default)
        for name, (_, default) in run_options().items()
        if name in config.run or (default is not inspect.Parameter.empty and name != "out")
    }
    lines += _table("run", run)
    return "\n".join(lines).rstrip("\n") + "\n"
