"""Ingest benchmark (issue 2): placeholder until the exporters land (see git history)."""
