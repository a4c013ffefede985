"""The event of one drop record: impacts, the event window and its band levels per position.

The first steps of the processing of a drop (Hou et al. §3–4): impacts on the trigger channel
→ event window from the first onset → per position and quantity (first channel of each) the
band energy levels of the event. :func:`dropkit.dsp.analyze_recording` goes on from here to
the noise, the SNR and the metrics; a fit of noise-free simulated drops needs the event only
(:func:`drop_event`), through the very same steps.
"""

from __future__ import annotations

from dataclasses import dataclass

from dropkit.dsp._impacts import Impacts, detect_impacts
from dropkit.dsp._levels import BandLevels, band_levels
from dropkit.dsp._settings import AnalysisSettings
from dropkit.dsp._window import event_window, fill_nan
from dropkit.dsp.iec61260 import Bands
from dropkit.errors import AnalysisError, DropkitError
from dropkit.recording import Recording

#: quantities whose band levels are taken besides acceleration, at a known position: the ones a
#: computed insertion loss is stated in (force or velocity below a resilient layer, DIN 45673-4,
#: ISO 14837-1) and the wheel's displacement
LEVEL_QUANTITIES = ("acceleration", "velocity", "displacement", "force")


def recording_id(rec: Recording) -> str:
    """The record's ``meta["id"]``, else ``<section>-<drop>``."""
    rid = rec.meta.get("id")
    if rid:
        return str(rid)
    return f"{rec.meta.get('section', 'section')}-{rec.meta.get('drop', '?')}"


def level_key(position: str, quantity: str) -> str:
    """Key of a channel's levels and IL: the position for acceleration (``"rail"``), else
    position and quantity (``"base_force"``, ``"wheel_displacement"``)."""
    return position if quantity == "acceleration" else f"{position}_{quantity}"


def position_rows(rec: Recording) -> dict[str, int]:
    """First channel per position and quantity (:func:`level_key`; for acceleration the
    channel ``rec.signal(position)`` returns). A channel of position ``other`` has none: its
    position is unknown (an unmapped or misspelt name), so it has no level and no IL."""
    rows: dict[str, int] = {}
    for i, c in enumerate(rec.channels):
        if c.quantity not in LEVEL_QUANTITIES or c.position == "other":
            continue  # a trigger, voltage or temperature channel has no vibration level
        key = level_key(c.position, c.quantity)
        if key not in rows:
            rows[key] = i
    return rows


@dataclass(frozen=True)
class DropEvent:
    """What :func:`drop_event` finds in one record.

    ``recording`` is the record with its NaN runs filled (what every later window is cut
    from); ``window`` the event window; ``rows`` the channel row of each level key; ``levels``
    the event's band levels per level key.
    """

    recording: Recording
    impacts: Impacts
    window: Recording
    rows: dict[str, int]
    levels: dict[str, BandLevels]


def drop_event(rec: Recording, *, settings: AnalysisSettings, bands: Bands,
               n_fft: int | None = None) -> DropEvent:
    """Impacts, event window and event band levels of one drop record.

    Parameters
    ----------
    rec : Recording
        A drop record (SI units).
    settings : AnalysisSettings
        Window, impact detector, band method and trigger channel (``"best"`` when the record
        has no such channel).
    bands : Bands
        IEC 61260-1 bands of the levels.
    n_fft : int, optional
        FFT length of the ``"fft"`` method (default :func:`dropkit.dsp._bands.band_n_fft`).

    Returns
    -------
    DropEvent
        :class:`~dropkit.errors.AnalysisError` (naming the record) when no impact is found.
    """
    rec = fill_nan(rec)
    try:
        rec.index(settings.trigger_channel)
        trig = settings.trigger_channel
    except DropkitError:
        trig = "best"
    imp = detect_impacts(rec, channel=trig, settings=settings.impacts)
    if not imp.impacts:
        rid = recording_id(rec)
        raise AnalysisError(f"{rid}: no impact found on {imp.trigger_channel!r} "
                            f"(leave it out: exclude {rid})")
    spec = settings.window
    win = event_window(rec, onset_s=imp.first_onset_s, pre_s=spec.pre_s, length_s=spec.length_s)
    rows = position_rows(rec)
    flags = tuple(f for f in win.flags if f in ("padded", "nan_filled"))
    levels = {}
    for pos, row in rows.items():
        ch = rec.channels[row]
        levels[pos] = band_levels(win.data[row], fs_hz=rec.fs_hz, bands=bands,
                                  method=settings.method, quantity=ch.quantity, position=pos,
                                  channel=ch.name, clipped=ch.clipped, flags=flags + ch.flags,
                                  n_fft=n_fft)
    return DropEvent(recording=rec, impacts=imp, window=win, rows=rows, levels=levels)
