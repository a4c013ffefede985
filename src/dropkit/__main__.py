"""``python -m dropkit``: the command line.

A Ctrl-C while the command line is still importing ends it as a Ctrl-C during a command does
(click's one line ``Aborted!`` and exit code 1), never with a traceback.
"""

import sys

try:
    from dropkit.cli import main
except KeyboardInterrupt:
    sys.stderr.write("\nAborted!\n")
    raise SystemExit(1) from None

main()
