"""Results on disk: a saved :class:`~hoprs.Result` loads back equal, arrays bit for bit.

The file is an ``.npz`` archive (numpy's own, read without pickle): one array per array field, and a JSON
document ``__hoprs__`` with the format version, the hoprs version, the class, and every other field (floats
written by ``repr``, so they read back to the same double; settings dataclasses as tagged objects). Fields are
read off ``dataclasses.fields``, so a field added to the result classes is stored without this module changing.

A :class:`~hoprs.TreeResult` holds its tree (:class:`~hoprs.PlanarTree`), its :class:`~hoprs.TreeProblem` and
its :class:`~hoprs.TreeMotion` as tagged objects too; an array inside one of them (the motion's ``t``, ``q``,
...) is an array of the archive named by its path (``motion.q``), which the object refers to.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from . import config, tree
from ._hoprs import __version__

__all__ = ["FORMAT", "FORMAT_VERSION", "read", "savable", "stored_class", "write"]

FORMAT = "hoprs-result"
FORMAT_VERSION = 1
_META = "__hoprs__"

T = TypeVar("T")


# The classes a file may name inside a result: every dataclass exported by hoprs.config and hoprs.tree, and those
# registered by savable().
_SETTINGS: dict[str, type[Any]] = {
    name: getattr(module, name)
    for module in (config, tree)
    for name in module.__all__
    if dataclasses.is_dataclass(getattr(module, name))
}


def savable(cls: type[T]) -> type[T]:
    """Registers the dataclass ``cls`` as one a saved result may hold in a field (as a tree's result holds its
    :class:`~hoprs.TreeProblem`); returns ``cls``, so that it decorates the class."""
    _SETTINGS[cls.__name__] = cls
    return cls


def _encode(value: Any, where: str, arrays: dict[str, Any]) -> Any:
    """``value`` as JSON; an array inside an object goes into ``arrays`` under its path ``where``."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (np.bool_, np.integer, np.floating)):
        return value.item()
    if isinstance(value, tuple):
        return {"tuple": [_encode(v, f"{where}[{i}]", arrays) for i, v in enumerate(value)]}
    if isinstance(value, list):
        return {"list": [_encode(v, f"{where}[{i}]", arrays) for i, v in enumerate(value)]}
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {"dict": {k: _encode(v, f"{where}.{k}", arrays) for k, v in value.items()}}
    if isinstance(value, np.ndarray) and "." in where:
        arrays[where] = value
        return {"array": where}
    if dataclasses.is_dataclass(value) and type(value).__name__ in _SETTINGS:
        fields = {
            f.name: _encode(getattr(value, f.name), f"{where}.{f.name}", arrays) for f in dataclasses.fields(value)
        }
        return {"dataclass": type(value).__name__, "fields": fields}
    raise TypeError(f"cannot save {where}: a {type(value).__name__} (arrays, numbers, strings and settings only)")


def _decode(value: Any, arrays: dict[str, Any]) -> Any:
    """The value :func:`_encode` wrote; an object's arrays are taken from ``arrays``."""
    if not isinstance(value, dict):
        return value
    if "tuple" in value:
        return tuple(_decode(v, arrays) for v in value["tuple"])
    if "list" in value:
        return [_decode(v, arrays) for v in value["list"]]
    if "dict" in value:
        return {k: _decode(v, arrays) for k, v in value["dict"].items()}
    if "array" in value:
        return arrays[value["array"]]
    name = value["dataclass"]
    if name not in _SETTINGS:
        raise ValueError(f"unknown settings class {name!r}")
    fields = {k: _decode(v, arrays) for k, v in value["fields"].items()}
    if name == "Robot" and "stroke" in fields:
        # Format 1 before limits: the stroke was the leg's only limit, reported, not enforced.
        fields["limits"] = config.Limits(leg=(0.0, fields.pop("stroke")))
    return _SETTINGS[name](**fields)


def write(obj: Any, path: str | Path) -> Path:
    """Saves the dataclass ``obj`` (a Result, Trajectory or TreeResult) to exactly ``path`` (``.npz`` is the
    custom), via a temporary file so that an interrupted save leaves no half-written file."""
    path = Path(path)
    arrays: dict[str, Any] = {}
    scalars: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            arrays[f.name] = value
        else:
            scalars[f.name] = _encode(value, f.name, arrays)
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "hoprs_version": __version__,
        "class": type(obj).__name__,
        "fields": scalars,
        "arrays": sorted(arrays),
    }
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(temporary, "wb") as file:
            np.savez(file, **{_META: np.array(json.dumps(meta)), **arrays})
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def stored_class(path: str | Path) -> str | None:
    """The name of the class a file written by :func:`write` holds (``"Result"``, ``"TreeResult"``, ...), or
    ``None`` when ``path`` is not such a file; :func:`read` says why."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            meta = json.loads(str(archive[_META][()]))
    except Exception:  # any file read cannot answer; read() names the reason
        return None
    name = meta.get("class") if isinstance(meta, dict) and meta.get("format") == FORMAT else None
    return name if isinstance(name, str) else None


def read(path: str | Path, cls: type[T]) -> T:
    """Loads a file written by :func:`write` as a ``cls``; a file of another class or format is a ValueError."""
    path = Path(path)
    if not zipfile.is_zipfile(path):
        if not path.is_file():
            raise FileNotFoundError(2, "No such file", str(path))
        raise ValueError(f"{path}: not a hoprs result (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            meta = json.loads(str(archive[_META][()])) if _META in archive.files else {}
            arrays = {name: archive[name] for name in meta.get("arrays", [])}
    # A damaged archive can also claim a zip version or a compression that zipfile does not read
    # (NotImplementedError), hold a broken deflate stream (zlib.error), or an array header numpy cannot parse
    # (SyntaxError, tokenize.TokenError).
    except (
        zipfile.BadZipFile,
        EOFError,
        KeyError,
        ValueError,
        AttributeError,
        NotImplementedError,
        zlib.error,
        SyntaxError,
        tokenize.TokenError,
    ) as e:
        raise ValueError(f"{path}: not a hoprs result ({e})") from None
    if meta.get("format") != FORMAT or not isinstance(meta.get("format_version"), int):
        raise ValueError(f"{path}: not a hoprs result (no {_META} entry of format {FORMAT})")
    if meta["format_version"] > FORMAT_VERSION:
        raise ValueError(
            f"{path}: written in format {meta['format_version']} by hoprs {meta.get('hoprs_version')}; "
            f"this hoprs {__version__} reads format {FORMAT_VERSION} and older"
        )
    if meta.get("class") != cls.__name__:
        raise ValueError(f"{path}: holds a {meta.get('class')}, not a {cls.__name__}")
    known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    # Arrays named by a path (``motion.q``) belong to an object of a field, not to the result itself.
    unknown = (set(meta["fields"]) | {name for name in arrays if "." not in name}) - known
    if unknown:
        raise ValueError(
            f"{path}: fields unknown to hoprs {__version__}: {', '.join(sorted(unknown))} "
            f"(written by hoprs {meta.get('hoprs_version')})"
        )
    try:
        for array in arrays.values():
            array.setflags(write=False)
        kwargs: dict[str, Any] = {name: _decode(value, arrays) for name, value in meta["fields"].items()}
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: settings that this hoprs {__version__} cannot read: {e}") from None
    for name, array in arrays.items():
        if "." not in name:
            kwargs[name] = array
    return cls(**kwargs)
