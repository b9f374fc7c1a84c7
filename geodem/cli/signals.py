"""Ctrl-C and SIGTERM for every command: both stop it the same way (an engine's process is
taken down, the files written so far are kept), with the exit status 128 + the signal."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, ``timeout``, a batch scheduler): stopped as Ctrl-C is, so that an
    engine's process is taken down and the run directory keeps what was written."""


def listen_to_ctrl_c():
    """Take SIGINT as Ctrl-C even where the parent blocked or ignored it.

    A process inherits its signal mask and ignored signals through exec
    (a whole pytest session blocked SIGINT for its children, so that
    ``geodem`` never saw it); Ctrl-C must stop a run wherever it started.
    """
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        return              # main() called from a thread: signals are the caller's
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _terminated)


def _terminated(signum, frame):
    raise Terminated()


def interrupt_code(exc):
    """The exit status of an interrupted command: 128 + the signal's number."""
    return 143 if isinstance(exc, Terminated) else 130


def interrupt_of(exc):
    """The KeyboardInterrupt (Ctrl-C, or :class:`Terminated`) behind ``exc``, or None.

    Inside numba (a dispatch that unpickles cached kernels, or a compilation on a
    cold cache) the interrupt surfaces wrapped: a SystemError "returned a result
    with an exception set", or the compiler's own error, the interrupt in its
    chain of causes.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None
