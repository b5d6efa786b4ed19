"""``python -m admissible_energy`` and the ``admissible`` command: the command line.

The command line is loaded inside :func:`run`, so that Ctrl-C while it loads (before it
handles signals itself) ends in one line too, as it does once the command runs.
"""

import sys


def run() -> int:
    """Load and run the command line; the exit code."""
    try:
        from admissible_energy.studies.cli import main
    except KeyboardInterrupt:
        sys.stderr.write("admissible: interrupted; finished results are kept\n")
        return 130
    return main()


if __name__ == "__main__":
    raise SystemExit(run())
