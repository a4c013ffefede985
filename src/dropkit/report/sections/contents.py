"""The table of contents (draws only)."""

from __future__ import annotations

from dropkit.report._section import Section

SECTION = Section("contents")
