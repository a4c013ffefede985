"""Analysis of stored recordings on a Dask cluster: each worker reads its recordings from the
store's location itself.

:func:`dask_mapper` gives a :data:`dropkit.dsp._campaign.RecordingMapper` for
``analyze_section`` / ``analyze_campaign`` / ``campaign_insertion_loss``. The client reads the
catalog and sends each worker the store's *location* (an ``s3://`` URL, or the absolute path of
a folder store, for a cluster on one host or a shared file system), the object key of the
recording's Parquet file and its catalog entry — never a local temp path or the catalog
itself — so no worker needs the client's disk. Credentials are never sent: a worker takes them
from its own AWS environment or config, as the client does (a LocalCluster's workers inherit the
client's environment). The analysis is the same :func:`dropkit.dsp.analyze_recording` on the
same bytes, so the results equal an in-process run.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from dropkit.dsp import analyze_recording
from dropkit.dsp._bands import Bands
from dropkit.dsp._results import RecordingAnalysis
from dropkit.dsp._settings import AnalysisSettings
from dropkit.store import RecordingInfo, Store
from dropkit.store._objects import ObjectStore, worker_objects
from dropkit.store._store import load_stored


def analyze_stored(objects: ObjectStore, info: RecordingInfo, settings: AnalysisSettings,
                   bands: Bands) -> RecordingAnalysis:
    """Load one recording from the store's objects and analyse it (the task a worker runs).

    Parameters
    ----------
    objects : ObjectStore
        The store's objects, as :func:`~dropkit.store._objects.worker_objects` makes them.
    info : RecordingInfo
        The recording's catalog entry (key of its Parquet file, identity).
    settings : AnalysisSettings
    bands : Bands

    Returns
    -------
    RecordingAnalysis

    Examples
    --------
    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import AnalysisSettings, default_bands, synthetic_drop
    >>> from dropkit.store._objects import worker_objects
    >>> from dropkit.studies._stored import analyze_stored
    >>> tmp = tempfile.TemporaryDirectory()
    >>> store = Store(tmp.name)
    >>> res = store.add(synthetic_drop(), section="nomat", drop=1, source_name="s",
    ...                 source_bytes=b"s")
    >>> a = analyze_stored(worker_objects(store.objects), store.info(res.id),
    ...                    AnalysisSettings(), default_bands(10000.0))
    >>> a.id == res.id
    True
    >>> store.close()
    >>> tmp.cleanup()
    """
    rec = load_stored(objects, info.parquet_path, info)
    return analyze_recording(rec, settings=settings, bands=bands)


def dask_mapper(client: Any, store: Store) -> Callable[..., list[RecordingAnalysis]]:
    """A recording mapper that analyses on the workers of ``client`` (``distributed.Client``).

    Each recording is one task ``analyze_stored(location, entry, settings, bands)``; results
    come back in the order of the ids, ``on_recording`` is called as each one finishes. A task
    that fails (e.g. the object store unreachable from a worker) re-raises its error here.
    """
    from distributed import as_completed

    objects = worker_objects(store.objects)

    def mapper(ids: Sequence[str], settings: AnalysisSettings, bands: Bands,
               on_recording: Callable[[str], None] | None) -> list[RecordingAnalysis]:
        futures = {client.submit(analyze_stored, objects, store.info(rid), settings, bands,
                                 pure=False): rid for rid in ids}
        done: dict[str, RecordingAnalysis] = {}
        try:
            for fut in as_completed(futures, loop=client.loop):
                rid = futures[fut]
                done[rid] = fut.result()
                if on_recording is not None:
                    on_recording(rid)
        finally:
            client.cancel(list(futures))
        return [done[rid] for rid in ids]

    return mapper
