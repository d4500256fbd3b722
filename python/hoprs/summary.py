"""The compact table of a result, as text (``Result.summary()``) and as HTML (notebooks' ``_repr_html_``).

The rows that judge a motion come first, in the paper's words; then every other scalar or small-array field,
read off ``dataclasses.fields``, so that a field added to the result classes shows without this module changing.
"""

from __future__ import annotations

import dataclasses
import html
from typing import Any

import numpy as np

__all__ = ["html_table", "rows", "text"]

# Fields the first rows already show, or too large for a table.
_SHOWN = frozenset(
    {
        "problem",
        "swarm",
        "params",
        "t",
        "q",
        "u",
        "knots",
        "u_pieces",
        "history",
        "cost",
        "energy",
        "final_state",
        "evaluations",
        "stopped",
        "wall_time",
    }
)
_LABEL_WIDTH = 14


def _value(value: Any) -> str | None:
    """A field's value as table text, or None when it has no short form."""
    if value is None or isinstance(value, (bool, str, np.bool_)):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.10g}"
    if isinstance(value, np.ndarray) and value.size <= 6 and np.issubdtype(value.dtype, np.number):
        return "  ".join(f"{v:+.4e}" for v in value.ravel())
    return None


def rows(result: Any) -> list[tuple[str, str]]:
    """(label, value) pairs of a Result or Trajectory."""
    target = np.asarray(result.problem.target)
    out = [
        ("cost", f"{result.cost:.10g}"),
        ("energy", f"{result.energy:.10g}"),
        ("final state", "  ".join(f"{v:+.10f}" for v in result.final_state) + "   (psi, l, theta)"),
        ("target", "  ".join(f"{v:+.10f}" for v in target)),
        ("final error", f"{result.final_error:.3e}"),
        ("u(0)", f"({result.u[0, 0]:+.1e}, {result.u[0, 1]:+.1e})"),
        ("u(T)", f"({result.u[-1, 0]:+.1e}, {result.u[-1, 1]:+.1e})"),
        *(("limit", r.describe()) for r in result.limits),
    ]
    names = {f.name for f in dataclasses.fields(result)}
    if "evaluations" in names:
        out.append(("evaluations", f"{result.evaluations}" + ("  (stopped early)" if result.stopped else "")))
    if "wall_time" in names:
        out.append(("wall time", f"{result.wall_time * 1e3:.1f} ms"))
    for f in dataclasses.fields(result):
        shown = None if f.name in _SHOWN else _value(getattr(result, f.name))
        if shown is not None:
            out.append((f.name.replace("_", " "), shown))
    return out


def text(result: Any) -> str:
    """The rows as aligned plain text."""
    return "\n".join(f"{label:<{_LABEL_WIDTH - 1}} {value}" for label, value in rows(result))


def html_table(result: Any) -> str:
    """The rows as a small HTML table."""
    body = "".join(
        f"<tr><th style='text-align:left'>{html.escape(label)}</th><td><code>{html.escape(value)}</code></td></tr>"
        for label, value in rows(result)
    )
    return f"<table><caption>hoprs {html.escape(type(result).__name__)}</caption>{body}</table>"
