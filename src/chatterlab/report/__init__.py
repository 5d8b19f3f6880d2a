"""The paper report: analyses of the built-in cross slide, their figures and the HTML report."""

from chatterlab.report import figures
from chatterlab.report.html import render_report, write_report
from chatterlab.report.paper import PaperResults, assumptions, paper_results, swept_sine_inertance

__all__ = ["PaperResults", "assumptions", "figures", "paper_results", "render_report", "swept_sine_inertance", "write_report"]
