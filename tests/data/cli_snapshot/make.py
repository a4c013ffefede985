"""Write the CLI snapshots that ``tests/test_cli_snapshot.py`` compares against.

Run only when a change of the commands' help or of the demo report's wording is intended, then
read the diff of this folder before committing it:

    .venv/bin/python tests/data/cli_snapshot/make.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from test_cli_snapshot import (  # noqa: E402
    COMMANDS,
    demo_report_text,
    help_text,
    snapshot_name,
)


def main() -> None:
    for command in COMMANDS:
        (HERE / snapshot_name(command)).write_text(help_text(command), encoding="utf-8")
    # built outside the checkout, as the test builds it in pytest's tmp_path: a long path inside
    # the checkout would be wrapped differently around the page's watermark
    with tempfile.TemporaryDirectory() as tmp:
        (HERE / "demo_report.txt").write_text(demo_report_text(Path(tmp)), encoding="utf-8")


if __name__ == "__main__":
    main()
