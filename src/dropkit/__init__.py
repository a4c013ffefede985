"""dropkit — wheelset drop tests from field recordings to a signed insertion-loss report.

Notebook API::

    import dropkit
    store = dropkit.Store("dropkit-store")
    store.ingest_manifest("sample_data/campaign.toml")   # positions, units, ranges per file
    rec = store.load(store.recordings(section="nomat")[0].id)   # Recording (SI units)
    rec.plot()
    il = dropkit.dsp.campaign_insertion_loss(store)      # il.plot(), il.to_pandas()

``dropkit.read(path)`` reads one file of any supported format (give ``channel_map`` and
``units`` hints when the file does not name its positions).
"""

from __future__ import annotations

from dropkit.errors import DropkitError
from dropkit.recording import POSITIONS, Channel, Recording

#: the package version (pyproject.toml reads it from here)
__version__ = "0.1.0"


def read(path, **hints):  # noqa: ANN001, ANN201 - re-exported from dropkit.io
    """Read any supported file into a :class:`Recording` in SI units (see :func:`dropkit.io.read`).

    Parameters
    ----------
    path : path-like
        The source file (its format is sniffed; ``format=`` forces a reader).
    **hints
        Reader options, e.g. ``channel_map`` (column → position) and ``units`` (column → unit
        of the file, converted to SI: ``g`` → m/s² with g = 9.806 65 m/s², ISO 80000-3).

    Returns
    -------
    Recording
        Samples in SI units (acceleration in m/s²).

    Raises
    ------
    UnsupportedFormatError
        The file is missing or no reader recognises it.
    ReaderError
        A reader recognises the file but cannot read it (names the file and line).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import dropkit
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = Path(d) / "drop.csv"
    ...     _ = path.write_text("time_s,rail_g\\n0.000,0\\n0.001,1\\n0.002,2\\n")
    ...     rec = dropkit.read(path, channel_map={"rail_g": "rail"}, units={"rail_g": "g"})
    >>> rec.fs_hz, rec.signal("rail").tolist()
    (1000.0, [0.0, 9.80665, 19.6133])
    """
    from dropkit.io import read as _read

    return _read(path, **hints)


#: subpackages reachable as ``dropkit.dsp`` … after a plain ``import dropkit`` (loaded on first use)
_SUBPACKAGES = ("io", "store", "dsp", "sim", "report")


def __getattr__(name: str):  # noqa: ANN202
    import importlib

    if name == "Store":
        from dropkit.store import Store

        return Store
    if name in _SUBPACKAGES:
        return importlib.import_module(f"dropkit.{name}")
    raise AttributeError(f"module 'dropkit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__} - {"annotations"})


__all__ = ["POSITIONS", "Channel", "DropkitError", "Recording", "Store", "__version__", "read",
           *_SUBPACKAGES]
