"""Render the template data to a PDF with Typst (the ``typst`` PyPI package, compiler embedded).

The template folder (default: the repository's ``templates/``) is copied, plain files only (a
symbolic link is refused), into a private build folder next to ``/data.json`` (the template data,
see ``schema.json``) and ``/figures/*.svg``; its ``report.typ`` is compiled by a separate process
with that folder as the Typst root and within :class:`CompileLimits` (wall time, CPU time,
memory), so a template can reach nothing else: no network packages (an empty package path, a
dead proxy), no system fonts (only the fonts embedded in the compiler plus any in the
template's own ``fonts/`` folder), and a runaway template ends that process, not the caller.
The PDF is written to a temporary file beside ``out`` and renamed
(:func:`dropkit.store._files.write_atomic`), so a failed run never leaves a half-written file at
``out``.

Determinism: the PDF's creation date comes from ``timestamp`` (the CLI takes it from ``--date`` or
``SOURCE_DATE_EPOCH``); with the same data, figures and timestamp the bytes are identical.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, date, datetime
from pathlib import Path
from typing import Any

from dropkit.errors import ReportError
from dropkit.report._section import NAME
from dropkit.store._files import write_atomic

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
            raise ReportError(f"the date option {date_str!r} is not a date YYYY-MM-DD") from None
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


@dataclass(frozen=True)
class CompileLimits:
    """Limits of one Typst compile, enforced on a separate process (dropkit choice: the shipped
    template compiles in about 1 s of CPU and 0.3 GiB of address space).

    Attributes
    ----------
    wall_s : float
        Wall-clock time, s (the process is killed after it).
    cpu_s : int
        CPU time, s (``RLIMIT_CPU``).
    memory_mib : int
        Address space, MiB (``RLIMIT_AS``).
    """

    wall_s: float = 300.0
    cpu_s: int = 120
    memory_mib: int = 2048


DEFAULT_LIMITS = CompileLimits()

#: the child compiler's proxy for every URL: the discard port on the loopback interface, where
#: a connection is refused at once, so a ``@preview`` import cannot download anything
DEAD_PROXY = "http://127.0.0.1:9"
_CHILD = Path(__file__).with_name("_typst_child.py")


def copy_template(src: Path, dst: Path) -> None:
    """Copy the template folder ``src`` into ``dst``: plain files and folders only.

    A symbolic link (to a file or a folder, anywhere in the tree) or a special file is refused
    with a :class:`ReportError`: followed, it would put files from outside the folder (e.g.
    ``/etc/passwd``) into the PDF. Files are opened with ``O_NOFOLLOW``, so a link swapped in
    after the check is refused too.
    """
    src = Path(src).resolve()  # the folder itself may be reached through a link
    for dirpath, dirnames, filenames in os.walk(src):  # never follows links
        here = Path(dirpath)
        rel = here.relative_to(src)
        (dst / rel).mkdir(parents=True, exist_ok=True)
        for name in [*dirnames, *filenames]:
            mode = os.lstat(here / name).st_mode
            if stat.S_ISLNK(mode):
                raise ReportError(f"template {src}: {rel / name} is a symbolic link; a template "
                                  "folder may hold only plain files and folders")
            if not (stat.S_ISDIR(mode) or stat.S_ISREG(mode)):
                raise ReportError(f"template {src}: {rel / name} is not a plain file")
        for name in filenames:
            _copy_plain(here / name, dst / rel / name, f"template {src}: {rel / name}")


def _copy_plain(src: Path, dst: Path, shown: str) -> None:
    """Copy one plain file, opened with ``O_NOFOLLOW`` (a link is refused, ``shown`` names it)."""
    try:
        fd = os.open(src, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ReportError(f"{shown} is a symbolic link; a template folder may hold only "
                              "plain files and folders") from None
        raise
    with os.fdopen(fd, "rb") as fin:
        if not stat.S_ISREG(os.fstat(fin.fileno()).st_mode):
            raise ReportError(f"{shown} is not a plain file")
        with dst.open("wb") as fout:
            shutil.copyfileobj(fin, fout)


def copy_section_files(files: Mapping[str, Path], build: Path) -> None:
    """Put the Typst file of each section (``name → file``) at ``build/sections/<name>.typ``
    where the template folder brought none: a plugin section's file from beside its module.
    The same rules as :func:`copy_template`: a plain file, never a link."""
    for name, path in files.items():
        if not NAME.fullmatch(name):
            raise ReportError(f"report section name {name!r} is not a lower-case identifier")
        dst = build / "sections" / f"{name}.typ"
        if dst.exists():
            continue
        if not Path(path).is_file():
            raise ReportError(f"report section {name!r}: its template {path} does not exist")
        dst.parent.mkdir(exist_ok=True)
        _copy_plain(Path(path), dst, f"report section {name!r}: {path}")


def _child_env(build: Path) -> dict[str, str]:
    """The compiler's environment: no proxy but a dead one, caches inside the build folder."""
    env = {k: v for k, v in os.environ.items()
           if k in ("PATH", "LANG", "LC_ALL", "TMPDIR", "SYSTEMROOT")}
    for k in ("HTTPS_PROXY", "HTTP_PROXY", "ALL_PROXY"):
        env[k] = env[k.lower()] = DEAD_PROXY
    env.update(NO_PROXY="", no_proxy="", HOME=str(build), XDG_CACHE_HOME=str(build / ".cache"),
               XDG_DATA_HOME=str(build / ".data"))
    return env


def no_space_message(exc: OSError, folder: Path, what: str) -> str | None:
    """``no space left …`` with the free bytes of ``folder``'s file system, for ENOSPC/EDQUOT;
    None for other errors."""
    if exc.errno not in (errno.ENOSPC, errno.EDQUOT):
        return None
    try:
        free = f"{shutil.disk_usage(folder).free} bytes free"
    except OSError:
        free = "free space unknown"
    return f"no space left {what} ({free})"


def _tmp_root() -> Path:
    return Path(tempfile.gettempdir())


def compile_pdf(
    data: Mapping[str, Any],
    *,
    figures: Mapping[str, bytes],
    template_dir: Path,
    timestamp: datetime,
    limits: CompileLimits = DEFAULT_LIMITS,
    section_files: Mapping[str, Path] | None = None,
) -> tuple[bytes, tuple[str, ...]]:
    """Compile the template with ``data`` and ``figures``; return the PDF bytes and warnings.

    The template folder is copied (plain files only, :func:`copy_template`), with the
    ``section_files`` it lacks (:func:`copy_section_files`), into a private build folder under
    ``TMPDIR`` and compiled there by a separate process (``_typst_child.py``) within
    ``limits``, with that folder as the Typst root, no system fonts, an empty package path and
    no network; the build folder is removed in every case.

    Raises :class:`ReportError` (one line: message and template location) when the template is
    missing, holds a link, does not compile or exceeds a limit, or ``TMPDIR`` has no room.
    """
    template_dir = Path(template_dir)
    if not (template_dir / TEMPLATE_MAIN).is_file():
        raise ReportError(f"template folder {template_dir} has no {TEMPLATE_MAIN}")
    tmp_root = _tmp_root()
    try:
        with tempfile.TemporaryDirectory(prefix="dropkit-report-") as tmp:
            return _compile_in(Path(tmp), data, figures=figures, template_dir=template_dir,
                               timestamp=timestamp, limits=limits,
                               section_files=section_files or {})
    except OSError as exc:
        full = no_space_message(exc, tmp_root, f"in the temporary folder {tmp_root} (TMPDIR="
                                f"{os.environ.get('TMPDIR', 'not set')})")
        raise ReportError(full or f"cannot prepare the report build folder in {tmp_root}: "
                          f"{exc.strerror or exc}") from None


def _compile_in(build: Path, data: Mapping[str, Any], *, figures: Mapping[str, bytes],
                template_dir: Path, timestamp: datetime, limits: CompileLimits,
                section_files: Mapping[str, Path]) -> tuple[bytes, tuple[str, ...]]:
    copy_template(template_dir, build)
    copy_section_files(section_files, build)
    (build / "data.json").write_text(
        json.dumps(data, indent=1, ensure_ascii=False, allow_nan=False, sort_keys=False),
        encoding="utf-8",
    )
    fig_dir = build / "figures"
    fig_dir.mkdir(exist_ok=True)
    for name, svg in figures.items():
        (fig_dir / name).write_bytes(svg)
    out = build / ".dropkit-out.pdf"
    request = build / ".dropkit-request.json"
    request.write_text(json.dumps({
        "main": str(build / TEMPLATE_MAIN), "root": str(build), "out": str(out),
        "font_paths": [str(build / "fonts")] if (build / "fonts").is_dir() else [],
        "package_path": str(build / ".packages"),
        "package_cache_path": str(build / ".packages"),
        "timestamp": int(timestamp.timestamp()),
        "memory_bytes": limits.memory_mib * 2**20, "cpu_s": limits.cpu_s,
    }), encoding="utf-8")
    where_t = f"template {template_dir}"
    try:
        proc = subprocess.run([sys.executable, "-I", str(_CHILD), str(request)], cwd=build,
                              env=_child_env(build), capture_output=True, timeout=limits.wall_s,
                              check=False)
    except subprocess.TimeoutExpired:
        raise ReportError(f"{where_t} did not compile within the limit of {limits.wall_s:g} s "
                          "wall time (an endless loop?)") from None
    if proc.returncode != 0:
        code = proc.returncode
        how = (f"signal {signal.Signals(-code).name}" if code < 0 and -code in
               signal.valid_signals() else f"exit code {code}")
        said = next((ln.strip() for ln in proc.stderr.decode("utf-8", "replace").splitlines()
                     if ln.strip()), "")
        said = f" (compiler: {said[:120]})" if said else ""
        raise ReportError(f"{where_t}: the Typst compiler was stopped ({how}); a template must "
                          f"compile within {limits.memory_mib} MiB of memory and "
                          f"{limits.cpu_s} s of CPU time{said}")
    result = json.loads(proc.stdout.decode("utf-8").strip().splitlines()[-1])
    if not result["ok"] and "errno" in result:
        raise OSError(result["errno"], result["message"], result.get("path"))
    if not result["ok"]:
        msg = (result["message"].strip().splitlines() or ["error"])[0]
        if "package" in msg:
            msg += " (templates get no network packages: copy a package into the template folder)"
        where = _where(result.get("diagnostic", ""), build, template_dir)
        raise ReportError(f"{where_t} does not compile: {msg}{where}")
    warnings = tuple((w["message"].splitlines() or [""])[0]
                     + _where(w.get("diagnostic", ""), build, template_dir)
                     for w in result["warnings"])
    return out.read_bytes(), warnings


def export_build(folder: Path, data: Mapping[str, Any], figures: Mapping[str, bytes]) -> None:
    """Write ``data.json`` and ``figures/*.svg`` as the template sees them, for template
    authors (copy a template next to them and run ``typst compile --root FOLDER``)."""
    folder = Path(folder)
    (folder / "figures").mkdir(parents=True, exist_ok=True)
    write_atomic(folder / "data.json", json.dumps(data, indent=1, ensure_ascii=False,
                                                  allow_nan=False).encode("utf-8"))
    for name, svg in figures.items():
        write_atomic(folder / "figures" / name, svg)


def render_pdf(
    data: Mapping[str, Any],
    *,
    figures: Mapping[str, bytes],
    out: Path,
    timestamp: datetime,
    template_dir: Path | None = None,
    limits: CompileLimits = DEFAULT_LIMITS,
    section_files: Mapping[str, Path] | None = None,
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
    limits : CompileLimits
        Wall time, CPU time and memory of the compile.
    section_files : mapping of str to Path, optional
        The Typst file of each report section by name, for those the template folder lacks.

    Returns
    -------
    RenderResult
        The PDF's path, size (bytes), compile time (s) and Typst warnings.

    Raises
    ------
    ReportError
        The template is missing or does not compile, the compile exceeds ``limits``, or the
        PDF cannot be written (see :func:`compile_pdf`).

    Examples
    --------
    A one-line template (``report.typ`` reads the data as JSON) in a temporary folder:

    >>> import tempfile
    >>> from datetime import UTC, datetime
    >>> from pathlib import Path
    >>> from dropkit.report import render_pdf
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "report.typ").write_text("= Drop test report", encoding="utf-8")
    ...     res = render_pdf({"schema_version": 1}, figures={}, out=Path(d) / "r.pdf",
    ...                      timestamp=datetime(2026, 1, 5, tzinfo=UTC), template_dir=Path(d))
    ...     head = res.path.read_bytes()[:5]
    >>> head, res.n_bytes > 1000, res.warnings
    (b'%PDF-', True, ())
    """
    import time

    t0 = time.perf_counter()
    tdir = default_template_dir() if template_dir is None else Path(template_dir)
    pdf, warnings = compile_pdf(data, figures=figures, template_dir=tdir, timestamp=timestamp,
                                limits=limits, section_files=section_files)
    write_atomic(Path(out), pdf)
    return RenderResult(
        path=Path(out),
        n_bytes=len(pdf),
        runtime_s=time.perf_counter() - t0,
        warnings=warnings,
    )
