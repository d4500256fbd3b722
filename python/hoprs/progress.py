"""A progress bar for :func:`hoprs.optimize`, driven by its callback.

tqdm draws it when it is installed (the ``progress`` extra, also in ``test``); without tqdm a one-line bar of
our own takes its place, so the package keeps numpy as its only dependency and a missing tqdm costs only
looks. Either way the bar writes to stderr, and only when that is a terminal unless asked otherwise, so that
logs and pipes stay clean. It never stops the run: the callback returns None.
"""

from __future__ import annotations

import importlib
import sys
from types import TracebackType
from typing import Any, TextIO

__all__ = ["Progress"]


def _tqdm() -> Any:
    try:
        return importlib.import_module("tqdm").tqdm
    except ImportError:
        return None


class Progress:
    """``callback(iteration, best_cost)`` for :func:`hoprs.optimize` that shows ``iteration`` of ``total``
    and the best cost. Use as a context manager, or call :meth:`close` with the iterations the run made."""

    def __init__(
        self,
        total: int,
        *,
        enabled: bool | None = None,
        stream: TextIO | None = None,
        use_tqdm: bool | None = None,
        description: str = "swarm",
    ) -> None:
        self.total = total
        self.stream = sys.stderr if stream is None else stream
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.iteration = 0
        self.best_cost = float("nan")
        self._description = description
        tqdm = _tqdm() if use_tqdm is not False else None
        if use_tqdm and tqdm is None:
            raise ModuleNotFoundError("tqdm is not installed: pip install 'hoprs[progress]'")
        self._bar = None
        if tqdm is not None:
            self._bar = tqdm(
                total=total, desc=description, unit="it", file=self.stream, disable=not self.enabled, leave=True
            )

    def __call__(self, iteration: int, best_cost: float = float("nan")) -> None:
        step, self.iteration, self.best_cost = iteration - self.iteration, iteration, best_cost
        if self._bar is not None:
            if best_cost == best_cost:  # a batch's rows have no best cost to show
                self._bar.set_postfix_str(f"best {best_cost:.6g}", refresh=False)
            self._bar.update(step)
        elif self.enabled:
            self._draw()

    def _draw(self) -> None:
        width = 30
        done = width * self.iteration // max(self.total, 1)
        best = f"  best {self.best_cost:.6g}" if self.best_cost == self.best_cost else ""
        self.stream.write(
            f"\r{self._description} [{'#' * done}{'.' * (width - done)}] {self.iteration}/{self.total}{best}"
        )
        self.stream.flush()

    def close(self, iterations: int | None = None, best_cost: float | None = None) -> None:
        """Ends the bar at the run's ``iterations`` and ``best_cost`` (``len(result.history)`` and its last
        value: the callback is not called after the last iteration unless it falls on ``callback_every``), or
        where it stands."""
        if iterations is not None and iterations > self.iteration:
            self(iterations, self.best_cost if best_cost is None else best_cost)
        if self._bar is not None:
            self._bar.close()
        elif self.enabled:
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.close()
