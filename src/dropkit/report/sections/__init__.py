"""The report's sections, one module each, found by :func:`dropkit.report._section.registry`.

A module defines ``SECTION = Section(name, build=..., schema=..., template=...)``; the shipped
template (``templates/report.toml``) lists which ones the report has, in order, and draws each
with ``templates/sections/<name>.typ``. docs/extending.md, "A report section", adds one.
"""
