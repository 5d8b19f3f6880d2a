"""The paper report: the figures and the HTML report of the cross slide's analyses.

The analyses themselves (:func:`~chatterlab.models.paper.paper_results`, Table V, the exact check,
the δ and stroke studies) live in :mod:`chatterlab.models.paper`; this package draws and writes them.
"""

from chatterlab.report import figures
from chatterlab.report.html import render_report, write_report

__all__ = ["figures", "render_report", "write_report"]
