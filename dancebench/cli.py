"""The ``dancebench`` command line: one subcommand per stage (see ``dancebench -h``).

Each subcommand is a ``_cmd_*`` function taking the parsed arguments; errors derived
from :class:`~dancebench.errors.DancebenchError` are printed as one line and exit 2.
"""

from __future__ import annotations

import argparse
import sys

from dancebench.errors import DancebenchError


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="dancebench",
        description="Audio-driven dance motion analysis and synthesis, benchmarked "
                    "against a simulated world (Ofli et al., ICASSP 2008).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    del sub  # subcommands are added below by each stage
    return parser


def main(argv=None):
    """Run the command line; returns the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except DancebenchError as err:
        print(f"dancebench {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"dancebench {args.command}: interrupted; nothing half-written was kept",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
