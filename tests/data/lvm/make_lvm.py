"""Writes the committed LVM test files, laid out as NI's "Specification for the LabVIEW
Measurement File (.lvm)" describes (tab separator, CRLF, file header, segment headers,
``X_Value`` names row, ``Comment`` column). Run from anywhere: ``python make_lvm.py``.

Content (the truths the tests check):
- ``drop_two_segments.lvm``: LVM 2.0, ``Decimal_Separator`` ``,``, ``X_Columns`` One, 3 channels
  (Rail_Acc, Sleeper_Acc, Ballast_Acc) in g, ``Delta_X`` 0,0001 (10 kHz), two contiguous
  segments of 100 rows each. Sample k (0…199) of channel c is ``A_c * sin(2π · 500 Hz · k/fs)``
  with A = (2, 0.5, 0.1) g, printed with 6 decimals.
- ``no_x_column.lvm``: LVM 1.0 style (no Decimal_Separator tag: '.'), ``X_Columns`` No (empty
  first field), one segment of 50 rows, 2 channels in m/s^2, ``Delta_X`` 0.0002 (5 kHz), both
  channels constant 1.25 and -3.5 m/s^2.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).parent
FS = 10_000.0
AMPS_G = (2.0, 0.5, 0.1)
NAMES = ("Rail_Acc", "Sleeper_Acc", "Ballast_Acc")


def _file_header(decimal: str | None, x_columns: str) -> list[str]:
    lines = ["LabVIEW Measurement\t", "Writer_Version\t2" if decimal else "Writer_Version\t1",
             "Reader_Version\t2" if decimal else "Reader_Version\t1", "Separator\tTab"]
    if decimal:
        lines.append(f"Decimal_Separator\t{decimal}")
    lines += ["Multi_Headings\tNo", f"X_Columns\t{x_columns}", "Time_Pref\tRelative",
              "Operator\tdropkit-test", "Date\t2026/03/01", "Time\t10:15:30,5" if decimal
              else "Time\t10:15:30.5", "***End_of_Header***", "\t"]
    return lines


def _segment_header(names, samples, unit, x0, dx) -> list[str]:
    n = len(names)
    def row(tag, v):
        return tag + "".join("\t" + v for _ in range(n)) + "\t"
    return [f"Channels\t{n}\t", row("Samples", str(samples)), row("Date", "2026/03/01"),
            row("Time", "10:15:30,5"), row("Y_Unit_Label", unit), row("X_Dimension", "Time"),
            row("X0", x0), row("Delta_X", dx), "***End_of_Header***"]


def two_segments() -> str:
    lines = _file_header(",", "One")
    for seg in range(2):
        x0 = f"{seg * 100 / FS:.16E}".replace(".", ",")
        lines += _segment_header(NAMES, 100, "g", x0, "0,000100")
        lines.append("X_Value\t" + "\t".join(NAMES) + "\tComment")
        for k in range(seg * 100, seg * 100 + 100):
            t = k / FS
            vals = [a * math.sin(2 * math.pi * 500.0 * t) for a in AMPS_G]
            lines.append("\t".join(f"{v:.6f}".replace(".", ",") for v in (t, *vals)))
    return "\r\n".join(lines) + "\r\n"


def no_x_column() -> str:
    lines = _file_header(None, "No")
    lines += _segment_header(("accel rail", "accel sleeper"), 50, "m/s^2", "0.0000000000000000E+0",
                             "0.000200")
    lines.append("X_Value\taccel rail\taccel sleeper\tComment")
    lines += ["\t1.250000\t-3.500000" for _ in range(50)]
    return "\r\n".join(lines) + "\r\n"


if __name__ == "__main__":
    (HERE / "drop_two_segments.lvm").write_bytes(two_segments().encode("ascii"))
    (HERE / "no_x_column.lvm").write_bytes(no_x_column().encode("ascii"))
