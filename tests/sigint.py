"""For child processes that a test interrupts with SIGINT: a job started in the
background by a non-interactive shell inherits SIGINT *ignored*, and Python then
installs no KeyboardInterrupt handler, so the child would never feel the Ctrl-C. The
child restores the default before it starts (``Popen(..., preexec_fn=feel_ctrl_c)``)."""

import signal


def feel_ctrl_c() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
