"""Reporting: the report's blocks written as Markdown and HTML, the dashboard, the figures, the
aggregates and performance profiles, the claims table, the known limitations, the environment."""
