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
- ``multi_x_columns.lvm``: LVM 2.0, ``X_Columns`` Multi (``X_Value`` before every channel), the
  segment-header values in the column of the channel they describe (every other cell empty, as
  LabVIEW writes them); channels ax, ay in g and az in m/s^2; ``Delta_X`` 0.00025 (4 kHz);
  40 rows, row k: ax = 0.001·k, ay = −0.002·k, az = 0.5·k.
- ``trigger_channels.lvm``: LVM 2.0, ``X_Columns`` One, one segment of 60 rows at 2 kHz:
  Rail_Acc and Sleeper_Acc in g (0.01·k and −0.02·k), Trigger in Volts (0 for k < 30, else 5),
  Load in Newtons (100·k), Temp in Deg C (21.5), Pressure in MPa (0.25).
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


def _segment_header(names, samples, unit, x0, dx, *, multi=False) -> list[str]:
    """Tag rows; ``unit`` is one label or one per channel. ``multi``: each value stands in its
    channel's column, after an empty cell under the channel's X_Value column."""
    n = len(names)
    units = [unit] * n if isinstance(unit, str) else list(unit)
    gap = "\t" if multi else ""
    def row(tag, vals):
        return tag + "".join(("\t" + gap if k else "\t") + v for k, v in enumerate(vals)) + "\t"
    return [f"Channels\t{n}\t", row("Samples", [str(samples)] * n), row("Date", ["2026/03/01"] * n),
            row("Time", ["10:15:30,5"] * n), row("Y_Unit_Label", units),
            row("X_Dimension", ["Time"] * n), row("X0", [x0] * n), row("Delta_X", [dx] * n),
            "***End_of_Header***"]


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


def multi_x_columns() -> str:
    lines = _file_header(".", "Multi")
    names = ("ax", "ay", "az")
    lines += _segment_header(names, 40, ("g", "g", "m/s^2"), "0.0000000000000000E+0",
                             "0.000250", multi=True)
    lines.append("".join(f"X_Value\t{nm}\t" for nm in names) + "Comment")
    for k in range(40):
        t = f"{k * 0.00025:.6f}"
        lines.append("\t".join((t, f"{0.001 * k:.6f}", t, f"{-0.002 * k:.6f}", t,
                                f"{0.5 * k:.6f}")))
    return "\r\n".join(lines) + "\r\n"


def trigger_channels() -> str:
    lines = _file_header(".", "One")
    names = ("Rail_Acc", "Sleeper_Acc", "Trigger", "Load", "Temp", "Pressure")
    lines += _segment_header(names, 60, ("g", "g", "Volts", "Newtons", "Deg C", "MPa"),
                             "0.0000000000000000E+0", "0.000500")
    lines.append("X_Value\t" + "\t".join(names) + "\tComment")
    for k in range(60):
        vals = (k * 0.0005, 0.01 * k, -0.02 * k, 0.0 if k < 30 else 5.0, 100.0 * k, 21.5, 0.25)
        lines.append("\t".join(f"{v:.6f}" for v in vals))
    return "\r\n".join(lines) + "\r\n"


if __name__ == "__main__":
    (HERE / "drop_two_segments.lvm").write_bytes(two_segments().encode("ascii"))
    (HERE / "no_x_column.lvm").write_bytes(no_x_column().encode("ascii"))
    (HERE / "multi_x_columns.lvm").write_bytes(multi_x_columns().encode("ascii"))
    (HERE / "trigger_channels.lvm").write_bytes(trigger_channels().encode("ascii"))
