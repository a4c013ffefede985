"""The Typst compile of :func:`dropkit.report.render.compile_pdf`, run as a separate process.

``python -I _typst_child.py REQUEST.json``: sets the memory (address space) and CPU-time
limits of this process, compiles, writes the PDF to the request's ``out`` and prints one JSON
line: ``{"ok": true, "warnings": [...]}`` or ``{"ok": false, "message": ..., "diagnostic": ...}``
(a compile error), ``{"ok": false, "errno": N, ...}`` (a file error). A template that exhausts
a limit ends this process (SIGABRT, SIGKILL or SIGXCPU), not the caller.

Stand-alone on purpose (standard library and ``typst`` only): the caller runs it with ``-I``
(no user site, no ``PYTHON*`` variables), so nothing but the compiler is loaded.
"""

from __future__ import annotations

import json
import sys

try:
    import resource
except ImportError:  # not POSIX: the caller's wall-time limit is the only one
    resource = None


def _limit(kind: int, value: int) -> None:
    _soft, hard = resource.getrlimit(kind)
    if hard != resource.RLIM_INFINITY:
        value = min(value, hard)
    resource.setrlimit(kind, (value, hard))


def main(request_path: str) -> int:
    with open(request_path, encoding="utf-8") as fh:
        req = json.load(fh)
    if resource is not None:
        _limit(resource.RLIMIT_AS, int(req["memory_bytes"]))
        _limit(resource.RLIMIT_CPU, int(req["cpu_s"]))
    import typst

    try:
        pdf, warns = typst.compile_with_warnings(
            req["main"], root=req["root"], font_paths=req["font_paths"],
            ignore_system_fonts=True, format="pdf", timestamp=int(req["timestamp"]),
            package_path=req["package_path"], package_cache_path=req["package_cache_path"],
        )
        with open(req["out"], "wb") as fh:
            fh.write(bytes(pdf))
    except typst.TypstError as exc:
        result = {"ok": False, "message": getattr(exc, "message", str(exc)),
                  "diagnostic": getattr(exc, "diagnostic", "")}
    except RuntimeError as exc:  # older bindings raise a bare RuntimeError
        result = {"ok": False, "message": str(exc) or type(exc).__name__, "diagnostic": ""}
    except OSError as exc:
        result = {"ok": False, "errno": exc.errno, "message": exc.strerror or str(exc),
                  "path": exc.filename}
    else:
        result = {"ok": True, "warnings": [
            {"message": getattr(w, "message", str(w)),
             "diagnostic": getattr(w, "diagnostic", "")} for w in (warns or ())]}
    sys.stdout.write(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
