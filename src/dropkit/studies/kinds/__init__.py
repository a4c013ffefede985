"""The built-in study kinds, one module each declaring ``KIND``
(:class:`dropkit.studies.kind.StudyKind`); :data:`dropkit.studies.kind.KINDS` finds them, and
kinds of other packages (``docs/extending.md``, "A study kind").
"""

from __future__ import annotations

from dropkit.studies.kind import Settings
from dropkit.studies.spec import DEFAULT_DURATION_S, DEFAULT_WINDOW_LENGTH_S, SimSettings


def sim_settings(s: Settings) -> SimSettings:
    """The simulation settings a simulated kind shares: ``duration_s``, ``window_length_s``."""
    return SimSettings(duration_s=s.number("duration_s", DEFAULT_DURATION_S),
                       window_length_s=s.number("window_length_s", DEFAULT_WINDOW_LENGTH_S))
