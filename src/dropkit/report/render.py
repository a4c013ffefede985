"""Render the template data to a PDF with Typst (the ``typst`` PyPI package, compiler embedded).

The template folder (default: the repository's ``templates/``) is copied into a private build
folder next to ``/data.json`` (the template data, see ``schema.json``) and ``/figures/*.svg``; its
``report.typ`` is compiled with that folder as the Typst root, so a template can reach nothing
else: no network packages, no system fonts (only the fonts embedded in the compiler plus any in
the template's own ``fonts/`` folder). The PDF is written to a temporary file beside ``out`` and
renamed, so a failed run never leaves a half-written file at ``out``.

Determinism: the PDF's creation date comes from ``timestamp`` (the CLI takes it from ``--date`` or
``SOURCE_DATE_EPOCH``); with the same data, figures and timestamp the bytes are identical.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, date, datetime
from pathlib import Path
from typing import Any

from dropkit.errors import ReportError

#: file the Typst compiler is pointed at inside a template folder
TEMPLATE_MAIN = "report.typ"


def default_template_dir() -> Path:
    """The default template: ``templates/`` of the source tree, else the installed copy."""
    here = Path(__file__).resolve()
    for cand in (here.parents[3] / "templates", here.parent / "templates"):
        if (cand / TEMPLATE_MAIN).is_file():
            return cand
    raise ReportError("default template not found (templates/report.typ)")


def timestamp_from(date_str: str | None, env: Mapping[str, str] | None = None) -> datetime:
    """The report's creation time: ``--date YYYY-MM-DD``, else ``SOURCE_DATE_EPOCH``, else now.

    Both fixed sources give a UTC midnight / epoch instant, so the output is reproducible.
    """
    env = os.environ if env is None else env
    if date_str:
        try:
            d = date.fromisoformat(date_str)
        except ValueError:
            raise ReportError(f"--date {date_str!r} is not a date YYYY-MM-DD") from None
        return datetime(d.year, d.month, d.day, tzinfo=UTC)
    epoch = env.get("SOURCE_DATE_EPOCH")
    if epoch:
        try:
            return datetime.fromtimestamp(int(epoch), tz=UTC)
        except ValueError:
            raise ReportError(f"SOURCE_DATE_EPOCH={epoch!r} is not an integer") from None
    return datetime.now(tz=UTC).replace(microsecond=0)


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render_pdf` wrote.

    Attributes
    ----------
    path : Path
        The PDF.
    n_bytes : int
        Its size.
    runtime_s : float
        Wall time of compiling and writing, s.
    warnings : tuple of str
        Typst warnings (one line each).
    """

    path: Path
    n_bytes: int
    runtime_s: float
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": str(self.path),
            "n_bytes": self.n_bytes,
            "runtime_s": self.runtime_s,
            "warnings": list(self.warnings),
        }


def _where(diagnostic: str, build: Path, template: Path) -> str:
    """``file:line:col`` of the first location in a Typst diagnostic, with the template's path."""
    m = re.search(r"┌─\s*(\S+?):(\d+):(\d+)", diagnostic or "")
    if not m:
        return ""
    name = m.group(1)
    try:
        name = str(template / Path(name).resolve().relative_to(build.resolve()))
    except ValueError:
        pass
    return f" ({name}:{m.group(2)}:{m.group(3)})"


def compile_pdf(
    data: Mapping[str, Any],
    *,
    figures: Mapping[str, bytes],
    template_dir: Path,
    timestamp: datetime,
) -> tuple[bytes, tuple[str, ...]]:
    """Compile the template with ``data`` and ``figures``; return the PDF bytes and warnings.

    Raises :class:`ReportError` (one line: message and template location) when the template is
    missing or does not compile.
    """
    import typst

    template_dir = Path(template_dir)
    if not (template_dir / TEMPLATE_MAIN).is_file():
        raise ReportError(f"template folder {template_dir} has no {TEMPLATE_MAIN}")
    with tempfile.TemporaryDirectory(prefix="dropkit-report-") as tmp:
        build = Path(tmp)
        shutil.copytree(template_dir, build, dirs_exist_ok=True)
        (build / "data.json").write_text(
            json.dumps(data, indent=1, ensure_ascii=False, allow_nan=False, sort_keys=False),
            encoding="utf-8",
        )
        fig_dir = build / "figures"
        fig_dir.mkdir(exist_ok=True)
        for name, svg in figures.items():
            (fig_dir / name).write_bytes(svg)
        fonts = [str(build / "fonts")] if (build / "fonts").is_dir() else []
        try:
            pdf, warns = typst.compile_with_warnings(
                str(build / TEMPLATE_MAIN),
                root=str(build),
                font_paths=fonts,
                ignore_system_fonts=True,
                format="pdf",
                timestamp=timestamp,
            )
        except typst.TypstError as exc:
            where = _where(getattr(exc, "diagnostic", ""), build, template_dir)
            msg = getattr(exc, "message", str(exc)).splitlines()[0]
            raise ReportError(f"template {template_dir} does not compile: {msg}{where}") from None
        except RuntimeError as exc:  # older bindings raise a bare RuntimeError
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ReportError(f"template {template_dir} does not compile: {first}") from None
        warnings = tuple(
            getattr(w, "message", str(w)).splitlines()[0]
            + _where(getattr(w, "diagnostic", ""), build, template_dir)
            for w in (warns or ())
        )
    return bytes(pdf), warnings


def export_build(folder: Path, data: Mapping[str, Any], figures: Mapping[str, bytes]) -> None:
    """Write ``data.json`` and ``figures/*.svg`` as the template sees them, for template
    authors (copy a template next to them and run ``typst compile --root FOLDER``)."""
    folder = Path(folder)
    (folder / "figures").mkdir(parents=True, exist_ok=True)
    write_atomic(folder / "data.json", json.dumps(data, indent=1, ensure_ascii=False,
                                                  allow_nan=False).encode("utf-8"))
    for name, svg in figures.items():
        write_atomic(folder / "figures" / name, svg)


def write_atomic(path: Path, payload: bytes) -> None:
    """Write ``payload`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; a report is an ordinary file
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def render_pdf(
    data: Mapping[str, Any],
    *,
    figures: Mapping[str, bytes],
    out: Path,
    timestamp: datetime,
    template_dir: Path | None = None,
) -> RenderResult:
    """Compile the report and write it atomically to ``out``.

    Parameters
    ----------
    data : mapping
        The template data (``dropkit/report/schema.json``), JSON-serialisable, no NaN.
    figures : mapping of str to bytes
        SVG files by name; the data's ``figures`` entries refer to them as ``figures/<name>``.
    out : Path
        The PDF to write.
    timestamp : datetime
        Creation time written into the PDF (fixed → byte-identical output).
    template_dir : Path, optional
        A folder with ``report.typ`` (default: :func:`default_template_dir`).
    """
    import time

    t0 = time.perf_counter()
    tdir = default_template_dir() if template_dir is None else Path(template_dir)
    pdf, warnings = compile_pdf(data, figures=figures, template_dir=tdir, timestamp=timestamp)
    write_atomic(Path(out), pdf)
    return RenderResult(
        path=Path(out),
        n_bytes=len(pdf),
        runtime_s=time.perf_counter() - t0,
        warnings=warnings,
    )
