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
    """Read any supported file into a :class:`Recording` (see :func:`dropkit.io.read`)."""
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
