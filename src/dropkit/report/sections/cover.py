"""The cover page: identification, overall verdict and the scope statement (draws
only: its data is the report's identification and the other sections')."""

from __future__ import annotations

from dropkit.report._section import Section

SECTION = Section("cover", needs=("summary", "test_object", "results"))
