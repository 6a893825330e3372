"""Analysis of results: equilibria, regret curves and reports, on tidy pandas frames.

The report of a run (:mod:`analysis.reports.reproduce`) and its figures
(:mod:`analysis.reports.plots`), after
the figures 3, 4, 5, 7 and 8 of Rosman & Ramamoorthy (ICRA 2010):

* :func:`write_report` writes ``report.html`` (self-contained) and ``report.md`` for the
  directory ``nature-game reproduce --out`` filled; :func:`load_results` reads and checks its
  tables; :class:`ReportError` is raised for a missing directory or a malformed table;
* :func:`lane_use_plot`, :func:`game_value_plot`, :func:`weights_plot`,
  :func:`assessment_plot`, :func:`mwal_plot` draw the figures from the tidy tables;
* :func:`confidence_interval` gives a Student t confidence interval of a mean.

The report is made of the generic blocks of :mod:`analysis.reports.document` (headings, paragraphs,
tables, figures, rendered to HTML and Markdown), which other reports reuse;
:mod:`analysis.reports.browser`
checks in headless Chromium that a report's figures show.

The names are imported on first use, so that importing another module of this package does not
load matplotlib and seaborn (nor select matplotlib's ``Agg`` backend, which
:mod:`analysis.reports.plots` does).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from analysis.reports.plots import (
        assessment_plot,
        assessment_summary,
        confidence_interval,
        game_value_plot,
        lane_use_plot,
        mwal_plot,
        weights_plot,
    )
    from analysis.reports.reproduce import ReportError, Results, load_results, write_report

__all__ = [
    "ReportError",
    "Results",
    "assessment_plot",
    "assessment_summary",
    "confidence_interval",
    "game_value_plot",
    "lane_use_plot",
    "load_results",
    "mwal_plot",
    "weights_plot",
    "write_report",
]

_REPORT = frozenset({"ReportError", "Results", "load_results", "write_report"})


def __getattr__(name: str) -> Any:
    """The public names of the report modules (``analysis.reports``), on first use."""
    if name not in __all__:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(
        "analysis.reports.reproduce" if name in _REPORT else "analysis.reports.plots"
    )
    value = getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
