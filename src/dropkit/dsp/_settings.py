"""The settings of an analysis as objects, each default a named constant with its source.

:class:`ImpactSettings` are the impact detector's parameters
(:func:`dropkit.dsp._impacts.detect_impacts`); :class:`AnalysisSettings` is everything else one
analysis of drops fixes — the event window (:class:`~dropkit.dsp._window.WindowSpec`), the
impact settings, the band range and method, the mean over drops and the quality thresholds.
The CLI, the report and the studies build one :class:`AnalysisSettings` and pass it down; none
of them repeats a default.

This module imports neither scipy nor the analysis itself, so the CLI reads the defaults
(for ``--help``) without loading them.

Examples
--------
>>> from dropkit.dsp._settings import AnalysisSettings
>>> s = AnalysisSettings().replace(method="filterbank", pre_s=None)
>>> s.method, s.window.pre_s, s.impacts.k_on
('filterbank', 0.05, 8.0)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from dropkit.dsp._window import WindowSpec
from dropkit.dsp.iec61260 import DEFAULT_FMAX_HZ, DEFAULT_FMIN_HZ
from dropkit.options import Averaging, Method, check_option

# -- impact detection (dropkit.dsp._impacts; its module docstring explains each step) ------------
#: high-pass corner of the detection signal (4th-order Butterworth: −71 dB at 51.7 Hz, −34 dB at
#: 149.3 Hz, the track resonances of Hou et al. Fig. 5), below the pinned–pinned mode (1570.8 Hz)
DEFAULT_TRIGGER_HIGHPASS_HZ: float = 400.0
#: trigger level in noise standard deviations (8σ: ~1e-15 false alarms per Gaussian sample)
DEFAULT_K_ON: float = 8.0
#: release level in noise standard deviations
DEFAULT_K_OFF: float = 3.0
#: a new impact must exceed the background (the largest ringing excursion just before it) by
#: this factor (+4 dB). On the shipped simulator records (dropkit.sim, paper Table 1) the
#: smallest contact (the 4th without mat) rises 2.0–2.4× above its background, while the
#: ringing between contacts never grows by more than 1.3× over the same window: 1.6 is the
#: geometric middle of the two
DEFAULT_RISE: float = 1.6
#: background window, s: one period of the lowest mode the 400 Hz high-pass leaves visible
#: (≥ 200 Hz; 150 Hz is already −34 dB), so the window holds the ringing's envelope
DEFAULT_BACKGROUND_S: float = 0.005
#: re-arm once the envelope fell below this fraction of the current impact's peak (−6 dB), and
#: not before the dead time
DEFAULT_RELEASE: float = 0.5
#: peak-hold decay time constant, s: long against the half period of the modes the 400 Hz
#: 4th-order high-pass leaves visible (≥ 150 Hz → ≤ 3.3 ms), short against the bounce interval
#: (≥ 29 ms)
DEFAULT_HOLD_TAU_S: float = 0.01
#: first-peak search window after an onset, s: twice a quarter period of the lowest track
#: resonance (≈ 50 Hz, Hou et al. Fig. 5)
DEFAULT_PEAK_WINDOW_S: float = 0.01
#: the onset is the first sample above ``onset_k·σ`` and the background (5σ: a Gaussian noise
#: sample exceeds it with probability 6e-7, so noise never fakes an early onset)
DEFAULT_ONSET_K: float = 5.0
#: … and above ``q`` of the burst's rise over the background (5 %: the usual "onset at a few per
#: cent of the peak"; above the DAQ filter's pre-ringing, ≲ 1 % of the peak 1 ms before the
#: contact in dropkit.sim records, and reached < 0.5 ms after a contact starts)
DEFAULT_ONSET_FRACTION: float = 0.05
#: how far back from the trigger sample the onset is searched, and how long before a sample the
#: background envelope is taken, s (an impact's rise takes ≲ 1–2 ms; Hou et al. Fig. 9)
DEFAULT_ONSET_LOOKBACK_S: float = 0.003

# -- contact and flight grouping (dropkit.dsp._flights) ------------------------------------------
#: zero-phase low-pass of the rail acceleration that the wheel follows in contact (4th-order
#: Butterworth, forward–backward), Hz: above the track resonances that carry the wheel
#: (≈ 50 and 150 Hz, Hou et al. Fig. 5), below the 400 Hz detection band. dropkit choice, measured
#: on the simulator records (600 / 1200 kg, isolated / overlap pyramid, with and without mat):
#: every contact's release is found 0.3–1.6 ms early, every flight height within 0.02 mm of the
#: simulator's from the true touch times (0.07 mm from the detected onsets); 150–300 Hz give the
#: same grouping
DEFAULT_CONTACT_LOWPASS_HZ: float = 200.0
#: smallest flight (max rise of the wheel above the rail between two contacts), m, that
#: separates two impacts: the simulator's major-impact threshold
#: (:data:`dropkit.sim._impacts.MIN_FLIGHT_M`, where the choice is argued: 2 % of the 25 mm drop,
#: the smallest lift-off visible on Hou et al. Fig. 8); shorter flights are contact chatter
DEFAULT_MIN_FLIGHT_M: float = 0.5e-3
#: a burst closer than this to the current contact's estimated release is the release itself (or
#: ringing in contact), not a new touch, s. dropkit choice: twice the largest release-time error
#: on the simulator records (1.5 ms); the shortest real chatter flight there lasts 5.4 ms
#: (23 µm, 1200 kg, overlap pyramid, no mat)
DEFAULT_MIN_RESOLVED_FLIGHT_S: float = 0.003

# -- quality and averaging (dropkit.dsp._quality, dropkit.dsp._averaging) --------------------------
#: bands whose SNR lower bound is below this are unreliable, dB (dropkit choice: noise 10 dB
#: below the event adds at most 10·lg(1.1) = 0.41 dB to its level)
DEFAULT_SNR_MIN_DB: float = 10.0
#: repeatability threshold, dB: a drop deviating more from the section's median is flagged
#: (dropkit choice)
DEFAULT_REPEATABILITY_DB: float = 3.0
#: default confidence of intervals (dropkit choice: the usual 95 %)
DEFAULT_CONFIDENCE: float = 0.95
#: default trigger channel (a name or a position, or ``"best"``): the rail, where Hou et al. §3.1
#: read the impacts
DEFAULT_TRIGGER_CHANNEL: str = "rail"


@dataclass(frozen=True)
class ImpactSettings:
    """Parameters of the impact detector (:func:`dropkit.dsp._impacts.detect_impacts`).

    Attributes
    ----------
    k_on, k_off : float
        Trigger and release levels in noise standard deviations.
    rise, release : float
        Relative levels of the hysteresis (:mod:`dropkit.dsp._impacts`, steps 2–3).
    hold_tau_s, peak_window_s, onset_lookback_s : float
        Envelope decay, first-peak window and onset look-back, s.
    onset_k : float
        Onset level in noise standard deviations.
    onset_fraction : float
        Onset level as a fraction of the burst's rise above the background.
    background_s : float
        Length of the background window, s.
    trigger_highpass_hz : float or None
        Corner of the causal 4th-order Butterworth high-pass of the detection signal, Hz
        (``None``: detect on the raw signal). Peaks are always taken from the raw signals.
    contact_lowpass_hz : float
        Corner of the zero-phase low-pass giving the motion the wheel follows, Hz.
    min_flight_m : float
        Smallest flight between two impacts, m (shorter: chatter within one impact).
    min_resolved_flight_s : float
        A burst closer than this to the current contact's release is no new touch, s.
    noise_s : float or None
        Take the noise floor from the first ``noise_s`` seconds; None: from everything before
        the first coarse trigger (two passes).

    Examples
    --------
    >>> from dropkit.dsp import ImpactSettings
    >>> cfg = ImpactSettings().replace(k_on=6.0, trigger_highpass_hz=None)
    >>> cfg.k_on, cfg.k_off, cfg.trigger_highpass_hz
    (6.0, 3.0, None)
    >>> "noise_s" in cfg.to_dict()  # recorded only when set
    False
    """

    k_on: float = DEFAULT_K_ON
    k_off: float = DEFAULT_K_OFF
    rise: float = DEFAULT_RISE
    release: float = DEFAULT_RELEASE
    hold_tau_s: float = DEFAULT_HOLD_TAU_S
    peak_window_s: float = DEFAULT_PEAK_WINDOW_S
    onset_lookback_s: float = DEFAULT_ONSET_LOOKBACK_S
    onset_k: float = DEFAULT_ONSET_K
    onset_fraction: float = DEFAULT_ONSET_FRACTION
    background_s: float = DEFAULT_BACKGROUND_S
    trigger_highpass_hz: float | None = DEFAULT_TRIGGER_HIGHPASS_HZ
    contact_lowpass_hz: float = DEFAULT_CONTACT_LOWPASS_HZ
    min_flight_m: float = DEFAULT_MIN_FLIGHT_M
    min_resolved_flight_s: float = DEFAULT_MIN_RESOLVED_FLIGHT_S
    noise_s: float | None = None

    def replace(self, **changes: Any) -> ImpactSettings:
        """A copy with ``changes`` (field names); a change of None keeps the field, except for
        the fields whose None means something (``trigger_highpass_hz``, ``noise_s``)."""
        return _replace(self, changes, nullable=("trigger_highpass_hz", "noise_s"))

    def to_dict(self) -> dict[str, Any]:
        """The fields (what :attr:`dropkit.dsp._impacts.Impacts.settings` records, besides the
        grouping used): ``noise_s`` only when set."""
        out = dataclasses.asdict(self)
        if out["noise_s"] is None:
            del out["noise_s"]
        return out


@dataclass(frozen=True)
class AnalysisSettings:
    """How drops are analysed: one object for a whole campaign (every section the same way).

    Attributes
    ----------
    window : WindowSpec
        The event window (pre-trigger and length, s).
    impacts : ImpactSettings
        The impact detector's parameters.
    method : {"fft", "filterbank"}
        Band method (:mod:`dropkit.dsp._levels`).
    averaging : {"energy", "arithmetic"}
        Mean over the drops of a section (:mod:`dropkit.dsp._averaging`).
    fmin_hz, fmax_hz : float
        Nominal band range, Hz (trimmed to the bands below half the rate).
    trigger_channel : str
        Channel or position the impacts are detected on, or ``"best"``; a record without it
        falls back to ``"best"``.
    snr_min_db : float
        SNR lower bound a reliable band reaches, dB.
    repeatability_db : float
        Deviation from the section median beyond which a drop is flagged, dB.
    confidence : float
        Confidence of the intervals of the means.

    Examples
    --------
    >>> from dropkit.dsp import AnalysisSettings
    >>> cfg = AnalysisSettings().replace(pre_s=0.1, method="filterbank")
    >>> cfg.window, cfg.method, cfg.snr_min_db
    (WindowSpec(pre_s=0.1, length_s=1.0), 'filterbank', 10.0)
    >>> AnalysisSettings(method="wavelet")
    Traceback (most recent call last):
    ...
    dropkit.errors.DropkitError: method 'wavelet': must be one of fft, filterbank
    """

    window: WindowSpec = field(default_factory=WindowSpec)
    impacts: ImpactSettings = field(default_factory=ImpactSettings)
    method: Method = "fft"
    averaging: Averaging = "energy"
    fmin_hz: float = DEFAULT_FMIN_HZ
    fmax_hz: float = DEFAULT_FMAX_HZ
    trigger_channel: str = DEFAULT_TRIGGER_CHANNEL
    snr_min_db: float = DEFAULT_SNR_MIN_DB
    repeatability_db: float = DEFAULT_REPEATABILITY_DB
    confidence: float = DEFAULT_CONFIDENCE

    def __post_init__(self) -> None:
        check_option("method", self.method, Method)
        check_option("averaging", self.averaging, Averaging)

    def replace(self, **changes: Any) -> AnalysisSettings:
        """A copy with ``changes``: field names, or ``pre_s`` / ``length_s`` for the window; a
        change of None keeps the field (an option not given)."""
        _check_names(self, set(changes) - {"pre_s", "length_s"})
        changes = {k: v for k, v in changes.items() if v is not None}
        window = {k: changes.pop(k) for k in ("pre_s", "length_s") if k in changes}
        if window:
            changes["window"] = dataclasses.replace(changes.get("window", self.window), **window)
        return _replace(self, changes)

    def to_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "window": self.window.to_dict(),
                "impacts": self.impacts.to_dict()}


def _check_names(obj: Any, given: set[str]) -> None:
    names = {f.name for f in dataclasses.fields(obj)}
    unknown = sorted(given - names)
    if unknown:
        raise TypeError(f"{type(obj).__name__} has no setting {', '.join(unknown)} "
                        f"(settings: {', '.join(sorted(names))})")


def _replace(obj: Any, changes: dict[str, Any], nullable: tuple[str, ...] = ()) -> Any:
    _check_names(obj, set(changes))
    kept = {k: v for k, v in changes.items() if v is not None or k in nullable}
    return dataclasses.replace(obj, **kept) if kept else obj
