"""The run report: one self-contained HTML page and the same data as JSON."""

from bridgetwin.report.html import Figure, Report, Section, Table, render_html, write_report

__all__ = ["Figure", "Report", "Section", "Table", "render_html", "write_report"]
