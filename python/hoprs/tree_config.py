"""TOML problem files for a planar tree (:class:`hoprs.TreeProblem`): the robot's MJCF file, every joint's start
and target by its name there, the ranges, the speed and acceleration bounds, the flight and the run, as a text
file a researcher keeps beside the results::

    [tree]
    mjcf = "quadruped.xml"      the MJCF robot, relative to the file (hoprs.PlanarTree.from_mjcf)

    [problem]                   duration, intervals, momentum, rk4_steps of hoprs.TreeProblem, and
    ranges = "tree"             "tree" (the MJCF ranges, the default), [] (none) or the table below

    [problem.start]             every joint by name and theta (a missing table: all zeros)
    [problem.target]            every joint by name and theta (required)
    [problem.ranges]            joint = [low, high] or [] (none); a joint left out has none
    [problem.speed]             joint = bound (rad/s or m/s, > 0); a joint left out (or the table) has none
    [problem.acceleration]      joint = bound (rad/s^2 or m/s^2, > 0); likewise

    [run]                       seed, starts, samples, parallel (the keywords of hoprs.optimize for a tree)
                                and out (the output folder, relative to the file)

A file is a tree's when it has a ``[tree]`` table (:func:`is_tree_file`); ``hoprs run`` reads it here, any
other file by :mod:`hoprs.configfile`. Unknown tables or keys, wrong types and out-of-range values raise
:class:`hoprs.configfile.ConfigError` naming the file, the table, the key and what is allowed. :func:`dumps`
writes a file that :func:`loads` reads back to an equal :class:`TreeConfig`.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ._hoprs import __version__
from .configfile import ConfigError, RunTable, _kind, _toml
from .tree import PlanarTree
from .tree_planning import TreeProblem, plan_tree

__all__ = ["TreeConfig", "dumps", "is_tree_file", "load", "loads", "run_options"]

#: The keys of the [problem] table besides its inner tables: the fields of TreeProblem a file sets directly.
PROBLEM_KEYS = ("duration", "intervals", "momentum", "rk4_steps", "ranges")
#: The inner tables of [problem]: states, ranges and the speed and acceleration bounds by joint name.
INNER = ("start", "target", "ranges", "speed", "acceleration")


@dataclasses.dataclass(frozen=True)
class TreeConfig(RunTable):
    """A tree's run: the MJCF file ``mjcf`` its tree was read from, the :class:`hoprs.TreeProblem` and the
    ``run`` table (``seed``, ``out`` and the keywords listed by :func:`run_options`)."""

    mjcf: Path
    problem: TreeProblem
    run: Mapping[str, Any] = dataclasses.field(default_factory=lambda: {"seed": 0})


def run_options() -> dict[str, Any]:
    """The keys of the ``[run]`` table: name -> default. ``out`` is the output folder; the rest are the keyword
    arguments of :func:`hoprs.tree_planning.plan_tree` whose values a file can hold."""
    options = {
        name: parameter.default
        for name, parameter in inspect.signature(plan_tree).parameters.items()
        if parameter.kind is parameter.KEYWORD_ONLY and name != "initial"
    }
    options["out"] = None
    return options


def _toml_module() -> Any:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        try:
            import tomli as tomllib
        except ModuleNotFoundError:
            raise ConfigError("reading configuration files on Python 3.10 needs tomli: pip install tomli") from None
    return tomllib


def _parse(text: str, source: str) -> dict[str, Any]:
    tomllib = _toml_module()
    try:
        data: dict[str, Any] = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{source}: not valid TOML: {e}") from None
    return data


def is_tree_file(path: str | Path) -> bool:
    """Whether the TOML file ``path`` is a tree's (it has a ``[tree]`` table); a file that cannot be read or
    parsed raises :class:`~hoprs.configfile.ConfigError`."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror or e}") from None
    return "tree" in _parse(text, str(path))


def _table(data: Mapping[str, Any], name: str, source: str) -> dict[str, Any]:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: {name} must be a table [{name}], got {_kind(value)} ({_toml(value)})")
    return value


def _tree(table: Mapping[str, Any], folder: Path, where: str) -> tuple[Path, PlanarTree]:
    unknown = sorted(set(table) - {"mjcf"})
    if unknown:
        raise ConfigError(f"{where} {unknown[0]}: unknown key (allowed: mjcf)")
    if "mjcf" not in table:
        raise ConfigError(f'{where} mjcf: missing: the robot\'s MJCF file, e.g. mjcf = "robot.xml"')
    if not isinstance(table["mjcf"], str):
        raise ConfigError(f"{where} mjcf: expected a string, got {_kind(table['mjcf'])} ({_toml(table['mjcf'])})")
    path = Path(table["mjcf"])
    path = path if path.is_absolute() else folder / path
    if not path.is_file():
        raise ConfigError(f"{where} mjcf: no such file {path}")
    try:
        return path, PlanarTree.from_mjcf(path)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{where} mjcf: {path}: {e}") from None


def _ranges(value: Any) -> Any:
    """A file's ranges as :class:`hoprs.TreeProblem` takes them: ``[]`` is ``None`` (no range), also per joint."""
    if value == []:
        return None
    if isinstance(value, dict):
        return {joint: None if span == [] else span for joint, span in value.items()}
    return value


def _problem(tree: PlanarTree, table: Mapping[str, Any], source: str) -> TreeProblem:
    """The [problem] table and its inner tables as a :class:`hoprs.TreeProblem`, every key checked."""
    names = (*tree.joints, "theta")
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key not in PROBLEM_KEYS and key not in INNER:
            allowed = ", ".join([*PROBLEM_KEYS, *(f"[problem.{n}]" for n in INNER)])
            raise ConfigError(f"{source}: [problem] {key}: unknown key (allowed: {allowed})")
        if key in ("start", "target"):
            if not isinstance(value, dict):
                raise ConfigError(
                    f"{source}: [problem] {key}: must be a table [problem.{key}] of {', '.join(names)}, got "
                    f"{_kind(value)} ({_toml(value)})"
                )
            unknown = sorted(set(value) - set(names))
            if unknown:
                raise ConfigError(
                    f"{source}: [problem.{key}] {unknown[0]}: unknown joint (allowed: {', '.join(names)})"
                )
            kwargs[key] = value
        elif key == "ranges":
            if not (value in ("tree", []) or isinstance(value, dict)):
                raise ConfigError(
                    f'{source}: [problem] ranges: expected "tree" (the MJCF ranges), [] (none) or the table '
                    f"[problem.ranges] of joint = [low, high], got {_kind(value)} ({_toml(value)})"
                )
            kwargs[key] = _ranges(value)
        elif key in ("speed", "acceleration"):
            if not isinstance(value, dict):
                raise ConfigError(
                    f"{source}: [problem] {key}: must be a table [problem.{key}] of joint = bound, got "
                    f"{_kind(value)} ({_toml(value)})"
                )
            kwargs[key] = value
        else:
            kwargs[key] = value
    if "target" not in kwargs:
        raise ConfigError(f"{source}: [problem.target]: missing: the table of {', '.join(names)}")
    try:
        return TreeProblem(tree, **kwargs)
    except (TypeError, ValueError) as e:
        field = re.match(r"TreeProblem\.(\w+)(\['(\w+)'\])?", str(e))
        if field is None:
            raise ConfigError(f"{source}: [problem] {e}") from None
        name, joint = field.group(1), field.group(3)
        where = f"[problem.{name}] {joint}" if joint else f"[problem.{name}]" if name in INNER else f"[problem] {name}"
        raise ConfigError(f"{source}: {where}: {e}") from None


def _run(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    options = run_options()
    run: dict[str, Any] = {}
    for key, value in table.items():
        if key not in options:
            raise ConfigError(f"{where} {key}: unknown key (allowed: {', '.join(options)})")
        expected = str if key == "out" else type(options[key])
        if type(value) is not expected:
            raise ConfigError(f"{where} {key}: expected {_kind(expected())}, got {_kind(value)} ({_toml(value)})")
        run[key] = value
    bounds = {
        "seed": (0, 2**64 - 1, "[0, 2^64 - 1]"),
        "starts": (1, 256, "[1, 256]"),
        "samples": (2, 1_000_001, "[2, 1000001]"),
    }
    for key, (low, high, span) in bounds.items():
        if key in run and not low <= run[key] <= high:
            raise ConfigError(f"{where} {key}: must be an integer in {span}, got {run[key]}")
    run.setdefault("seed", 0)
    return run


def loads(text: str, source: str = "<string>", *, folder: str | Path | None = None) -> TreeConfig:
    """Reads a tree's file from TOML ``text``; ``source`` names it in error messages, and a relative ``mjcf``
    path is taken from ``folder`` (default: the current folder)."""
    data = _parse(text, source)
    allowed = ("tree", "problem", "run")
    for name in data:
        if name not in allowed:
            raise ConfigError(f"{source}: unknown table [{name}] (allowed: {', '.join(allowed)})")
    mjcf, tree = _tree(
        _table(data, "tree", source), Path(folder) if folder is not None else Path(), f"{source}: [tree]"
    )
    problem = _problem(tree, _table(data, "problem", source), source)
    return TreeConfig(mjcf, problem, _run(_table(data, "run", source), f"{source}: [run]"))


def load(path: str | Path) -> TreeConfig:
    """Reads the tree's file ``path``; a relative ``mjcf`` or ``out`` is taken relative to the file's folder."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror or e}") from None
    config = loads(text, str(path), folder=path.parent)
    if config.out is not None and not config.out.is_absolute():
        config = dataclasses.replace(config, run={**config.run, "out": str(path.parent / config.out)})
    return config


def dumps(config: TreeConfig, *, header: str | None = None, folder: str | Path | None = None) -> str:
    """``config`` as the text of a TOML file that :func:`loads` reads back to an equal :class:`TreeConfig`; the
    MJCF path is written relative to ``folder`` (the folder the file goes to) where one is given."""
    header = header or f"hoprs {__version__} tree problem (see hoprs.TreeProblem)"
    problem = config.problem
    start, target, ranges = problem.values
    names = (*problem.tree.joints, "theta")
    mjcf = os.path.relpath(config.mjcf.resolve(), Path(folder).resolve()) if folder is not None else config.mjcf
    lines = [f"# {line}" for line in header.splitlines()] + ["", "[tree]", f"mjcf = {_toml(str(mjcf))}", ""]
    lines += ["[problem]"] + [f"{key} = {_toml(getattr(problem, key))}" for key in PROBLEM_KEYS[:-1]]
    if all(span is None for span in ranges):
        lines.append("ranges = []")
    lines.append("")
    for name, values in (("start", start), ("target", target)):
        lines += [f"[problem.{name}]"] + [f"{n} = {_toml(v)}" for n, v in zip(names, values, strict=True)] + [""]
    if any(span is not None for span in ranges):
        lines.append("[problem.ranges]")
        lines += [
            f"{joint} = {_toml(list(span))}" for joint, span in zip(problem.tree.joints, ranges, strict=True) if span
        ]
        lines.append("")
    for name, bounds in zip(("speed", "acceleration"), problem.bounds, strict=True):
        if any(b is not None for b in bounds):
            lines.append(f"[problem.{name}]")
            lines += [f"{joint} = {_toml(b)}" for joint, b in zip(problem.tree.joints, bounds, strict=True) if b]
            lines.append("")
    run = {name: config.run.get(name, default) for name, default in run_options().items() if name != "out"}
    if "out" in config.run:
        run["out"] = config.run["out"]
    lines += ["[run]"] + [f"{key} = {_toml(value)}" for key, value in run.items()]
    return "\n".join(lines) + "\n"
