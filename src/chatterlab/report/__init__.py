"""The paper report: the figures and the HTML report of the cross slide's analyses.

The analyses themselves (:func:`~chatterlab.models.paper.paper_results`, Table V, the exact check,
the δ and stroke studies) live in :mod:`chatterlab.models.paper`; this package draws and writes them:
:mod:`~chatterlab.report.figures` (matplotlib, PNG and SVG files), :mod:`~chatterlab.report.interactive`
(Plotly, for ``report.html``; optional extra ``web``) and :mod:`~chatterlab.report.html`.
"""

from chatterlab.report import figures, interactive
from chatterlab.report.html import render_report, write_report

__all__ = ["figures", "interactive", "render_report", "write_report"]
