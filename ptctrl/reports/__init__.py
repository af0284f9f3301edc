"""Self-contained HTML reports (figures embedded) shared by every report command."""

from ptctrl.reports.html import HtmlPage, figure_to_data_uri

__all__ = ["HtmlPage", "figure_to_data_uri"]
