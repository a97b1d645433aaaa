"""Comparison reports for material scientists: HTML (and PDF) from an experiment's results."""

from brdfval.reports.report import build_report
from brdfval.reports.results import ExperimentResults, load_results

__all__ = ["build_report", "load_results", "ExperimentResults"]
