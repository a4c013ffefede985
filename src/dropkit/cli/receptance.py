"""`dropkit` commands of this group (registered on import)."""

from __future__ import annotations

from dropkit.cli.app import app  # noqa: F401
