"""Shared by the store tests (no tests here): synthetic Recordings and a subprocess writer."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from dropkit.recording import Channel, Recording

FS_HZ = 10_000.0
#: this tree's sources, first on a child's path whatever the parent's working folder
SRC = str(Path(__file__).resolve().parents[1] / "src")


def child_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a child Python process that must import this tree's dropkit."""
    path = os.pathsep.join(filter(None, [SRC, os.environ.get("PYTHONPATH")]))
    return {**os.environ, "PYTHONPATH": path, **(extra or {})}


def make_recording(seed: int, *, n_samples: int = 2_000, fs_hz: float = FS_HZ) -> Recording:
    """Three channels (rail, sleeper, ballast) of seeded Gaussian noise, m/s²."""
    rng = np.random.default_rng(seed)
    data = rng.normal(scale=(100.0, 10.0, 1.0), size=(n_samples, 3)).T.copy()
    chans = (Channel("ch1", "rail"), Channel("ch2", "sleeper"), Channel("ch3", "ballast"))
    return Recording(data=data, fs_hz=fs_hz, channels=chans, meta={"reader": "test"})


#: a child process that adds recordings ``seeds`` to the store ``root`` via ``Store.add``;
#: prints one line per result; waits for the file ``go`` (if given) before starting
WRITER = textwrap.dedent(
    """
    import sys, time, pathlib
    sys.path.insert(0, {tests!r})
    from test_store_util import make_recording
    from dropkit.store import Store
    root, go, seeds = sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3:]]
    store = Store(root)
    print("ready", flush=True)
    if go != "-":
        while not pathlib.Path(go).exists():
            time.sleep(0.002)
    for s in seeds:
        res = store.add(make_recording(s), section=f"sec{{s % 2}}", drop=s,
                        source_name=f"seed{{s}}", source_bytes=f"seed={{s}}".encode())
        print(res.status, res.id, flush=True)
    """
).format(tests=str(Path(__file__).parent))


def spawn_writer(
    root: Path, seeds: list[int], *, go: Path | None = None, env: dict[str, str] | None = None
) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", WRITER, str(root), str(go) if go else "-", *map(str, seeds)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=child_env(env),
    )


def run_together(procs: list[subprocess.Popen], go: Path) -> list[tuple[str, str]]:
    """Release writers that each printed ``ready`` and wait for ``go`` at once; their
    ``(stdout, stderr)``, each checked to have exited 0."""
    for p in procs:
        assert p.stdout.readline().strip() == "ready"
    go.touch()
    outs = [p.communicate(timeout=120) for p in procs]
    for p, (_, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
    return outs


def files_under(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}
