"""The ``voxcast`` command installed with the package: the same program as the release binary
(``voxcast-cli``'s ``run_from_args``), run inside this Python process."""

from __future__ import annotations

import signal
import sys
from typing import List, Optional

from . import _voxcast as _native


def main(argv: Optional[List[str]] = None) -> None:
    """Console-script entry point: runs ``voxcast ARGS…`` and exits with its status.

    The signals are set as the binary has them: Ctrl-C (SIGINT) ends the process at once, as it
    ends the binary (Python's own handler would only raise KeyboardInterrupt after the render,
    which runs outside the interpreter), and a closed pipe (SIGPIPE) ends it quietly
    (``voxcast info --json FILE | head``), where Python ignores SIGPIPE by default.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    args = list(sys.argv if argv is None else argv)
    # Python has not written to stdout/stderr yet, but flush so nothing interleaves with the
    # program's own writes to the same file descriptors.
    sys.stdout.flush()
    sys.stderr.flush()
    sys.exit(_native.cli_main(args))
