"""Export a :class:`~dropkit.recording.Recording` to the formats other analysis tools import.

- ``mat``: MATLAB 5 ``.mat`` (:func:`scipy.io.savemat`, compressed): one column vector per
  channel named as its Parquet column (``rail``, ``sleeper``, …), ``time_s``, the matrix
  ``data`` (samples × channels), ``channels`` / ``positions`` / ``units`` / ``units_in`` (cell
  arrays of char), ``fs_hz``, ``t0`` (ISO 8601 UTC or empty), ``recording_id``, ``section``,
  ``drop``. MATLAB: ``s = load("x.mat"); plot(s.time_s, s.rail)``.
- ``uff``: Universal File Format dataset 58 (function at nodal DOF), one record per channel,
  written by the maintained ``pyuff`` library: function type 1 (time response), even abscissa
  from 0 s in steps of 1/fs, ordinate data type 4 (real, double precision), ordinate
  specific data type by quantity (acceleration 12, velocity 11, displacement 8, force 13,
  abscissa time 17), response node = channel number, direction +Z (3, the drop is vertical);
  ``id1`` = channel name, ``id2`` = recording and position, ``id4`` = t0.
- ``csv``: a text export with ``;`` delimiter and ``,`` decimal separator (the regional format
  of much of Europe, as spreadsheet software there reads it), samples in SI units with
  :data:`CSV_SIGNIFICANT` significant digits, a metadata block and a units row
  (:func:`dropkit.io._csv_export.write_dewesoft_csv`; dropkit reads it back).

Samples stay in SI units (acceleration m/s²) in every format; the units are named in the file.
:func:`export_store` writes recordings of a store, one file each (``dropkit export``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from dropkit.errors import DropkitError
from dropkit.recording import Recording

if TYPE_CHECKING:
    from dropkit.tables import Table

#: export formats (``dropkit export --to``)
ExportFormat = Literal["mat", "uff", "csv"]
#: file extension per format
EXTENSIONS = {"mat": ".mat", "uff": ".uff", "csv": ".csv"}

#: UFF 58 specific data type per quantity (UFF dataset 58, record 8/9 field 1)
UFF_DATA_TYPE = {"acceleration": 12, "velocity": 11, "displacement": 8, "force": 13}
UFF_TIME = 17
#: UFF 58 length / force unit exponents of the ordinate, SI: m/s² → length 1, force 0
UFF_EXPONENTS = {"acceleration": (1, 0), "velocity": (1, 0), "displacement": (1, 0),
                 "force": (0, 1)}
#: significant digits of the csv export (dropkit choice: DBL_DIG, the most a decimal keeps through
#: float64; a g value converted to m/s² then prints ``-0,4567349171``, not the product's 17 digits
#: ``-0,45673491709999997``; relative change ≤ 5e-15, far below a 24-bit converter's 6e-8 step)
CSV_SIGNIFICANT = 15


def _identity(rec: Recording) -> tuple[str, str, int | None]:
    m = rec.meta
    drop = m.get("drop")
    return str(m.get("id") or m.get("recording_id") or ""), str(m.get("section") or ""), (
        None if drop is None else int(drop))


def _matlab_name(name: str, taken: set[str]) -> str:
    """A valid MATLAB identifier (letter first, letters/digits/underscores, ≤ 63 chars)."""
    base = re.sub(r"\W", "_", name, flags=re.ASCII).strip("_") or "ch"
    if not base[0].isalpha():
        base = f"ch_{base}"
    base = base[:63]
    out, k = base, 2
    while out in taken:
        out = f"{base[:59]}_{k}"
        k += 1
    taken.add(out)
    return out


def to_mat(rec: Recording, path: str | Path) -> Path:
    """Write ``rec`` as a MATLAB 5 ``.mat`` file (see the module docstring); returns ``path``."""
    from scipy.io import savemat

    from dropkit.store._parquet import column_names

    path = Path(path)
    rec_id, section, drop = _identity(rec)
    taken = {"data", "time_s", "fs_hz", "t0", "channels", "positions", "units", "units_in",
             "recording_id", "section", "drop", "columns"}
    cols = [_matlab_name(c, taken) for c in column_names(rec.channels)]
    doc = {
        "fs_hz": float(rec.fs_hz),
        "t0": rec.t0.isoformat() if rec.t0 else "",
        "recording_id": rec_id, "section": section,
        "drop": np.nan if drop is None else float(drop),
        "time_s": (np.arange(rec.n_samples) / rec.fs_hz)[:, None],
        "data": np.ascontiguousarray(rec.data.T),
        "columns": np.array(cols, dtype=object),
        "channels": np.array(list(rec.names), dtype=object),
        "positions": np.array(list(rec.positions), dtype=object),
        "units": np.array([c.unit for c in rec.channels], dtype=object),
        "units_in": np.array([c.unit_in for c in rec.channels], dtype=object),
        **{c: rec.data[i][:, None] for i, c in enumerate(cols)},
    }
    try:
        savemat(path, doc, do_compression=True, oned_as="column")
    except OSError as exc:
        raise DropkitError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path


def to_uff58(rec: Recording, path: str | Path) -> Path:
    """Write ``rec`` as UFF dataset 58 records, one per channel (see the module docstring)."""
    import pyuff

    path = Path(path)
    rec_id, section, drop = _identity(rec)
    where = f"{section} drop {drop}" if drop is not None else section
    sets = []
    for i, ch in enumerate(rec.channels):
        length_exp, force_exp = UFF_EXPONENTS[ch.quantity]
        sets.append(pyuff.prepare_58(
            func_type=1, ver_num=0, load_case_id=0,
            id1=ch.name[:80], id2=f"{rec_id} {ch.position} {where}"[:80],
            id3=f"dropkit export, {ch.quantity} in {ch.unit}"[:80],
            id4=(rec.t0.isoformat() if rec.t0 else "NONE")[:80], id5="NONE",
            rsp_ent_name=(section or "dropkit")[:10], rsp_node=i + 1, rsp_dir=3,
            ref_ent_name="NONE", ref_node=0, ref_dir=0,
            ord_data_type=4, num_pts=rec.n_samples, abscissa_spacing=1, abscissa_min=0.0,
            abscissa_inc=1.0 / rec.fs_hz, z_axis_value=0.0,
            abscissa_spec_data_type=UFF_TIME, abscissa_len_unit_exp=0,
            abscissa_force_unit_exp=0, abscissa_temp_unit_exp=0, abscissa_axis_units_lab="s",
            ordinate_spec_data_type=UFF_DATA_TYPE[ch.quantity],
            ordinate_len_unit_exp=length_exp, ordinate_force_unit_exp=force_exp,
            ordinate_temp_unit_exp=0, ordinate_axis_units_lab=ch.unit,
            orddenom_spec_data_type=0, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0,
            orddenom_temp_unit_exp=0, orddenom_axis_units_lab="NONE",
            z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
            z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE",
            data=np.asarray(rec.data[i], dtype=np.float64),
            x=np.arange(rec.n_samples) / rec.fs_hz,
        ))
    try:
        if path.exists():
            path.unlink()
        pyuff.UFF(str(path)).write_sets(sets, mode="add")
    except OSError as exc:
        raise DropkitError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path


def to_csv_decimal_comma(rec: Recording, path: str | Path) -> Path:
    """Write ``rec`` as ``;``-delimited text with ``,`` as the decimal separator, SI units."""
    from dropkit.io._csv_export import write_dewesoft_csv

    rec_id, section, drop = _identity(rec)
    extra = {"Recording": rec_id, "Section": section, "Drop": "" if drop is None else drop}
    try:
        return write_dewesoft_csv(rec, path, units={c.name: c.unit for c in rec.channels},
                                  delimiter=";", decimal=",", significant=CSV_SIGNIFICANT,
                                  extra_header=extra)
    except OSError as exc:
        raise DropkitError(f"{path}: cannot write: {exc.strerror or exc}") from None


WRITERS = {"mat": to_mat, "uff": to_uff58, "csv": to_csv_decimal_comma}


def export(rec: Recording, path: str | Path, *, fmt: ExportFormat) -> Path:
    """Write ``rec`` to ``path`` in ``fmt`` (``"mat"``, ``"uff"`` or ``"csv"``)."""
    from dropkit.options import check_option

    return WRITERS[check_option("format", fmt, ExportFormat)](rec, path)


def export_name(section: str, drop: str, rec_id: str, ext: str) -> str:
    """``<section>[_drop<n>]_<id><ext>``, each user string a single file-name component
    (:func:`dropkit.store._sanitize.path_component`: percent-encoded, no separator, no leading
    dot), so a section named ``../x`` or ``/x`` stays a plain name in the export folder."""
    from dropkit.store._sanitize import path_component

    return (f"{path_component(section)}{'_drop' if drop else ''}{drop}_"
            f"{path_component(rec_id, what='recording id')}{ext}")


def export_store(store: Any, out: str | Path, *, fmt: ExportFormat, ids: Sequence[str] = (),
                 section: str | None = None) -> Table:
    """Export recordings of a :class:`~dropkit.store.Store` into the folder ``out``, one file
    ``<section>[_drop<n>]_<id><ext>`` each: those of ``ids`` (ids or prefixes; default every
    recording), of ``section`` only when given (names through :func:`export_name`, so a file
    never leaves ``out``). Returns the table of what was written (what ``dropkit export``
    prints)."""
    from dropkit.tables import Col, Table

    infos = [store.info(i) for i in ids] if ids else store.recordings(section=section)
    infos = [i for i in infos if section is None or i.section == section]
    if not infos:
        raise DropkitError("nothing to export: no recording matches")
    try:
        Path(out).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DropkitError(f"{out}: cannot create the folder: {exc.strerror or exc}") from None
    rows = []
    folder = Path(out).resolve()
    for info in infos:
        drop = "" if info.drop is None else str(info.drop)
        path = folder / export_name(info.section, drop, info.id, EXTENSIONS[fmt])
        if path.parent != folder:  # export_name never yields a separator; kept as the guarantee
            raise DropkitError(f"{path}: would leave the export folder {folder}")
        export(store.load(info.id), path, fmt=fmt)
        rows.append([info.id, info.section, drop, str(path)])
    return Table(f"exported {len(rows)} recordings ({fmt})",
                 ["id", "section", Col("drop", True), "file"], rows)
