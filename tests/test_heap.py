"""The heap setting of study processes (dropkit._heap), measured by the kernel's page-fault
count: a 1 MiB array allocated and freed 200 times is faulted in afresh each time under Dask's
worker malloc setting (256 pages a time), and once under keep_freed_memory."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from dropkit._heap import keep_freed_memory
from dropkit.studies._engine import dask_client

#: 1 MiB arrays, each touched in full, 200 times: ≥ 51 200 page faults when each is mapped anew
LOOPS, PAGES = 200, 256

FAULT_LOOP = f"""
import resource, numpy as np
def faults():
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range({LOOPS}):
        a = np.ones({PAGES} * 4096, dtype=np.uint8)
        del a
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
"""

glibc = pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")


def _faults_in_child(keep: bool) -> int:
    """Page faults of the loop in a fresh process started the way a Dask nanny starts one."""
    code = FAULT_LOOP + ("from dropkit._heap import keep_freed_memory\n"
                         "assert keep_freed_memory()\n" if keep else "") + "print(faults())"
    env = os.environ | {"MALLOC_TRIM_THRESHOLD_": "65536"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    return int(out.stdout)


@glibc
def test_freed_memory_is_reused_instead_of_faulted_in_again() -> None:
    assert _faults_in_child(keep=False) >= 0.9 * LOOPS * PAGES
    assert _faults_in_child(keep=True) < 0.05 * LOOPS * PAGES


@glibc
def test_study_workers_and_client_keep_freed_memory() -> None:
    namespace: dict = {}
    exec(FAULT_LOOP, namespace)  # noqa: S102 - the loop above, shared with the child process
    with dask_client(workers=1) as info:
        per_worker = info.client.run(namespace["faults"])
    assert list(per_worker.values())[0] < 0.05 * LOOPS * PAGES
    assert keep_freed_memory() is True
