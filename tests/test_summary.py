"""Summaries: the text table, and the HTML table notebooks show, with every short field of the result."""

import dataclasses
import html.parser

import numpy as np

import hoprs
from hoprs import summary


class _Cells(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.cells: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: object) -> None:
        self.tags.append(tag)
        if tag in ("th", "td"):
            self.cells.append("")

    def handle_data(self, data: str) -> None:
        if self.cells:
            self.cells[-1] += data


def test_html_table_has_one_row_per_summary_row() -> None:
    res = hoprs.optimize(swarm=hoprs.Swarm(iterations=20), seed=5)
    parser = _Cells()
    parser.feed(res._repr_html_())
    rows = summary.rows(res)
    assert parser.tags.count("tr") == len(rows) and parser.tags[0] == "table"
    assert parser.cells == [cell for row in rows for cell in row]
    labels = [label for label, _ in rows]
    for label in ("cost", "energy", "final state", "final error", "u(0)", "u(T)", "evaluations", "seed"):
        assert label in labels
    assert dict(rows)["cost"] == f"{res.cost:.10g}" and dict(rows)["seed"] == "5"


@dataclasses.dataclass(frozen=True, eq=False)
class Extended(hoprs.Result):
    note: str = "later"
    converged: bool = True
    kkt: float = 1.25e-9
    gaps: np.ndarray = dataclasses.field(default_factory=lambda: np.array([1.0, -2.0]))
    big: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(50))


def test_fields_added_later_appear_without_code_changes() -> None:
    res = hoprs.optimize(swarm=hoprs.Swarm(iterations=20))
    extended = Extended(**{f.name: getattr(res, f.name) for f in dataclasses.fields(res)})
    rows = dict(summary.rows(extended))
    assert rows["note"] == "later" and rows["converged"] == "True" and rows["kkt"] == "1.25e-09"
    assert rows["gaps"] == "+1.0000e+00  -2.0000e+00" and "big" not in rows
    assert summary.rows(extended)[: len(summary.rows(res))] == summary.rows(res)
    assert "<code>later</code>" in extended._repr_html_()


def test_text_and_html_escape_nothing_lost() -> None:
    traj = hoprs.simulate(hoprs.Problem(), np.zeros(8))
    assert "evaluations" not in summary.text(traj)  # a trajectory has no run
    assert summary.text(traj).splitlines()[0].startswith("cost          ")
    assert "<table>" in traj._repr_html_() and "&lt;" not in traj._repr_html_()
