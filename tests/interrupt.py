"""For tests that Ctrl-C a child process: the child must get SIGINT's default action.

A non-interactive shell starts background jobs with SIGINT ignored (POSIX), and a child
inherits that; Python then installs no KeyboardInterrupt handler, and a test's Ctrl-C would
go unheard (seen when the suite ran as such a background job). ``preexec_fn=interruptible``
gives the child the default action back before it execs, so Python installs its handler.
"""

import signal


def interruptible() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
