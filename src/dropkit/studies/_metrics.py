"""Summary metrics and design targets of a sweep point: ``il_max:40:125``, ``bounce_mm``,
``il_min:63:63>=10`` (the grammar of :mod:`dropkit.options`). A refused value is a
:class:`~dropkit.errors.StudyOptionError` naming the setting (``metrics``, ``target``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from dropkit.errors import StudyOptionError
from dropkit.options import parse_number


def _number(text: str, setting: str, item: str) -> float:
    return parse_number(text, setting=setting, item=item, error=StudyOptionError)

#: metric kinds over a band range [lo, hi] Hz (nominal band frequencies, inclusive)
BAND_METRICS = ("il_max", "il_mean", "il_min", "f_il_min")
#: metric kinds without a band range
SCALAR_METRICS = ("bounce_mm",)


@dataclass(frozen=True)
class Metric:
    """A named summary of one sweep point.

    ``il_max`` / ``il_mean`` / ``il_min``: max / arithmetic mean / min of the IL in dB over the
    bands whose nominal frequency lies in [lo_hz, hi_hz]; ``f_il_min``: the nominal frequency of
    the band of minimum IL in that range, Hz (the mat resonance, where the mat amplifies);
    ``bounce_mm``: first bounce of the wheel on the treated section, mm.

    Attributes
    ----------
    kind : str
        One of :data:`BAND_METRICS` or :data:`SCALAR_METRICS`.
    lo_hz, hi_hz : float or None
        The band range, Hz (nominal band frequencies, inclusive); None for a scalar metric.

    Examples
    --------
    >>> from dropkit.studies import Metric
    >>> m = Metric("il_mean", 40.0, 125.0)
    >>> m.name, m.unit
    ('il_mean:40:125', 'dB')
    >>> Metric("bounce_mm").unit, Metric("f_il_min", 10.0, 100.0).unit
    ('mm', 'Hz')
    """

    kind: str
    lo_hz: float | None = None
    hi_hz: float | None = None

    @property
    def name(self) -> str:
        if self.lo_hz is None:
            return self.kind
        return f"{self.kind}:{self.lo_hz:g}:{self.hi_hz:g}"

    @property
    def unit(self) -> str:
        return {"bounce_mm": "mm", "f_il_min": "Hz"}.get(self.kind, "dB")


def parse_metric(text: str) -> Metric:
    """Parse one ``--metric`` value: ``KIND:LO:HI`` (band range in Hz) or a scalar kind.

    Parameters
    ----------
    text : str
        E.g. ``"il_max:40:125"`` or ``"bounce_mm"``.

    Returns
    -------
    Metric

    Raises
    ------
    StudyOptionError
        Setting ``metrics``: an unknown kind, a band metric without its range, or not
        0 < LO <= HI.

    Examples
    --------
    >>> from dropkit.studies import parse_metric
    >>> parse_metric("il_max:40:125")
    Metric(kind='il_max', lo_hz=40.0, hi_hz=125.0)
    >>> parse_metric("bounce_mm").name
    'bounce_mm'
    >>> parse_metric("il_max:125:40")
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: metrics 'il_max:125:40': need 0 < LO <= HI (Hz)
    """
    parts = [p.strip() for p in text.split(":")]
    kind = parts[0]
    if kind in SCALAR_METRICS and len(parts) == 1:
        return Metric(kind)
    if kind not in BAND_METRICS or len(parts) != 3:
        raise StudyOptionError("metrics", f" {text!r}: expected one of "
                               f"{', '.join(k + ':LO:HI' for k in BAND_METRICS)}, "
                               f"{', '.join(SCALAR_METRICS)}")
    lo, hi = _number(parts[1], "metrics", text), _number(parts[2], "metrics", text)
    if not 0 < lo <= hi:
        raise StudyOptionError("metrics", f" {text!r}: need 0 < LO <= HI (Hz)")
    return Metric(kind, lo, hi)


_TARGET = re.compile(r"^(?P<metric>[^<>=]+?)\s*(?P<op>>=|<=|>|<)\s*(?P<value>[^<>=]+)$")
_OPS = {">=": np.greater_equal, "<=": np.less_equal, ">": np.greater, "<": np.less}


@dataclass(frozen=True)
class Target:
    """A design target ``metric op value`` (e.g. ``il_min:63:63>=10``: at least 10 dB at 63 Hz).

    Attributes
    ----------
    metric : Metric
        The metric compared.
    op : {">=", "<=", ">", "<"}
        The comparison.
    value : float
        The limit, in the metric's unit (``metric.unit``: dB, Hz or mm).

    Examples
    --------
    >>> from dropkit.studies import Metric, Target
    >>> t = Target(Metric("il_min", 63.0, 63.0), ">=", 10.0)
    >>> t.text
    'il_min:63:63>=10'
    >>> t.met([12.5, 9.0, float("nan")]).tolist()  # IL at 63 Hz of three designs, dB
    [True, False, False]
    """

    metric: Metric
    op: str
    value: float

    @property
    def text(self) -> str:
        return f"{self.metric.name}{self.op}{self.value:g}"

    def met(self, x: np.ndarray) -> np.ndarray:
        """Boolean array: where ``x`` (metric values) meets the target (NaN never does)."""
        x = np.asarray(x, dtype=float)
        with np.errstate(invalid="ignore"):
            return np.where(np.isnan(x), False, _OPS[self.op](x, self.value))


def parse_target(text: str) -> Target:
    """Parse a ``--target`` value, ``METRIC OP VALUE`` (operators ``>=``, ``<=``, ``>``, ``<``).

    Parameters
    ----------
    text : str
        E.g. ``"il_min:63:63>=10"`` (at least 10 dB in the 63 Hz band).

    Returns
    -------
    Target

    Raises
    ------
    StudyOptionError
        Setting ``target``: no operator (with a hint when a shell took ``>=10`` as a
        redirection), or a malformed metric or value.

    Examples
    --------
    >>> from dropkit.studies import parse_target
    >>> t = parse_target("il_min:63:63 >= 10")
    >>> t.metric.name, t.op, t.value
    ('il_min:63:63', '>=', 10.0)
    >>> parse_target("il_min:63:63")
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: target 'il_min:63:63': expected METRIC>=VALUE ...;
    quote the target: --target 'il_min:63:63>=10'
    """
    m = _TARGET.match(text.strip())
    if m is None:
        hint = ""
        if not any(op in text for op in _OPS):  # a shell took `>=10` as a redirection
            hint = "; quote the target: --target 'il_min:63:63>=10'"
        raise StudyOptionError("target", f" {text!r}: expected METRIC>=VALUE (e.g. "
                               f"'il_min:63:63>=10'){hint}")
    return Target(parse_metric(m["metric"]), m["op"], _number(m["value"], "target", text))
