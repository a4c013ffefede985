"""Channel position from a channel's name or topic (English and Chinese field spellings).

The campaign manifest and ``--map`` always win over this guess: cables get swapped in the field.
"""

from __future__ import annotations

import re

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
