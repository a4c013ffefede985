"""What a channel's name says: its position (English and Chinese field spellings), its unit
(:func:`split_unit`), and which channels a user selected by name (:func:`match_names`).

The campaign manifest and ``--map`` always win over this guess: cables get swapped in the field.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence

from dropkit.recording import POSITIONS

#: position → name fragments that identify it (checked case-insensitively, in this order)
_FRAGMENTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("sleeper", ("sleeper", "tie", "schwelle", "轨枕")),
    ("ballast", ("ballast", "bed", "schotter", "道床", "道砟", "道碴")),
    ("rail", ("rail", "schiene", "钢轨", "轨道")),
    ("wheel", ("wheel", "车轮", "轮对")),
)


def infer_position(name: str) -> str:
    """Best guess of the position of a channel called ``name`` (``"other"`` when unsure).

    >>> infer_position("/accel/rail"), infer_position("钢轨加速度"), infer_position("CH7")
    ('rail', 'rail', 'other')
    """
    lowered = name.strip().lower()
    if lowered in POSITIONS:
        return lowered
    tokens = set(re.split(r"[^0-9a-z\u4e00-\u9fff]+", lowered))
    for position, fragments in _FRAGMENTS:
        for frag in fragments:
            if frag.isascii():
                # whole tokens or token prefixes ("rail_acc", "sleeper2"), not substrings of words
                if any(t == frag or t.startswith(frag) for t in tokens if t):
                    return position
            elif frag in name:
                return position
    return "other"


# -- units in names ----------------------------------------------------------------------------
#: ``Rail [g]``, ``rail (m/s²)``, ``rail {g}``: a unit in brackets at the end
_BRACKETED = re.compile(r"^(.*?)\s*[\[({]\s*([^\[\](){}]+?)\s*[\])}]\s*$")


def split_unit(name: str, known: Callable[[str], bool]) -> tuple[str, str | None]:
    """``(channel name, unit)`` of a column name that carries its unit, else ``(name, None)``.

    Recognised (``known(unit)`` must accept the unit):

    - in brackets at the end: ``Rail [g]``, ``rail (m/s²)`` → name ``Rail`` / ``rail``;
    - as quantity/unit (ISO 80000-1 §7.1, a value is the quantity divided by its unit):
      ``a_rail/g``, ``a_rail / (m/s^2)`` → name ``a_rail``;
    - as a suffix after ``_``: ``rail_acc_g``, ``CH1_ms2``, ``accel_m_s2`` (``m/s2``),
      ``vel_mm_s`` (``mm/s``) — the name stays as written (it is an identifier). A one-letter
      suffix other than ``g`` is not taken for a unit (dropkit choice: ``rail_v``, ``rail_h``,
      ``sleeper_x`` name directions far more often than volts or hours).

    >>> ok = lambda u: u in ("g", "m/s2", "ms2")
    >>> split_unit("Rail [g]", ok), split_unit("a_rail/g", ok), split_unit("CH1_ms2", ok)
    (('Rail', 'g'), ('a_rail', 'g'), ('CH1_ms2', 'ms2'))
    """
    s = name.strip()
    m = _BRACKETED.match(s)
    if m and m.group(1).strip().rstrip("/").strip() and known(m.group(2)):
        return m.group(1).strip().rstrip("/").strip(), m.group(2).strip()
    base, slash, unit = s.partition("/")
    unit = unit.strip()
    if slash and base.strip() and unit and not any(c in base for c in "[({") and known(unit):
        inner = unit[1:-1].strip() if unit[:1] + unit[-1:] in ("()", "[]") else unit
        return base.strip(), inner
    tokens = s.split("_")
    for k in (3, 2, 1):
        if len(tokens) <= k or not all(tokens[-k:]):
            continue
        unit = "/".join(tokens[-k:])
        if (len(unit) > 1 or unit.lower() == "g") and known(unit):
            return s, unit
    return s, None


def uniquify(names: Iterable[str], sep: str) -> list[str]:
    """``names`` made unique: each repeat of a name gets the first ``{sep}2``, ``{sep}3``, … that
    no name has, so a name as written keeps it (with ``_``: ``a, a, a`` → ``a, a_2, a_3``;
    ``a, a, a_2`` → ``a, a_3, a_2``).
    """
    names = list(names)
    taken, seen, out = set(names), set(), []
    for name in names:
        if name in seen:
            k = 2
            while f"{name}{sep}{k}" in taken:
                k += 1
            name = f"{name}{sep}{k}"
            taken.add(name)
        seen.add(name)
        out.append(name)
    return out


def match_names(wanted: Sequence[str], names: Sequence[str],
                aliases: Sequence[str] = ()) -> tuple[list[int], list[str]]:
    """Indices into ``names`` of the ``wanted`` channels, in the order wanted, and the wanted
    entries that match no channel.

    A wanted entry matches a name exactly, else case-insensitively; ``aliases`` (same length as
    ``names``, e.g. the column headings before the unit was split off) are tried last.
    """
    rows: list[int] = []
    missing: list[str] = []
    for w in wanted:
        key = w.strip()
        for pool in (names, aliases):
            hit = next((i for i, n in enumerate(pool) if n == key), None)
            if hit is None:
                hit = next((i for i, n in enumerate(pool) if n.strip().lower() == key.lower()),
                           None)
            if hit is not None:
                break
        if hit is None:
            missing.append(w)
        elif hit not in rows:
            rows.append(hit)
    return rows, missing
