"""The ``baclns-codegen`` command: the Rust command line, run inside this process.

The wheel cannot ship the Rust binary next to the native module (maturin builds either
one or the other per wheel), so the native module contains the command line compiled from
the same source (``src/main.rs``), and this entry point hands it the arguments and exits
with its status.
"""

import os
import signal
import sys


def main() -> None:
    """Run ``baclns-codegen`` with ``sys.argv`` and exit with its status."""
    from ._native import run_cli

    # As for the binary: Ctrl-C ends the program at once (Python would only notice it
    # after the native call returns), and a closed pipe is an error the command reports.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    argv = [os.path.basename(sys.argv[0]) or "baclns-codegen", *sys.argv[1:]]
    sys.stdout.flush()
    sys.exit(run_cli(argv))


if __name__ == "__main__":
    main()
