"""``python -m dropkit``: the command line.

A Ctrl-C while the command line is still importing ends it with click's one line ``Aborted!``
and exit code 1, never with a traceback. A command's own module is imported when the command
runs (:data:`dropkit.cli.app.COMMANDS`), so a Ctrl-C then ends it as during the command.
"""

import sys

try:
    from dropkit.cli import main
except KeyboardInterrupt:
    sys.stderr.write("\nAborted!\n")
    raise SystemExit(1) from None

main()
