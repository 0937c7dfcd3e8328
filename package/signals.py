"""Ctrl-C and SIGTERM at any moment of the ``freeswing`` command.

The command line imports pydrake, matplotlib and Dask, which takes seconds.
While it loads (``while_loading``), a Ctrl-C (SIGINT) or a SIGTERM ends the
process at once, with one line and exit 130 (143 for SIGTERM): nothing has
been written yet, so nothing needs cleaning up, and no half-imported module
gets to print a traceback. Once it is loaded (``while_running``), a Ctrl-C is
a KeyboardInterrupt and a SIGTERM a ``Terminated``, which each command ends
cleanly (``freeswing.scenarios.common.execute``). Once the command has its
exit code (``after_running``), both are ignored while the interpreter shuts down:
Python resets its handlers to the defaults as it exits, and a Ctrl-C in those
milliseconds would end a finished run by the signal (-2), saying nothing.
"""

import contextlib
import os
import signal
import threading

EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like a Ctrl-C so that every ``except KeyboardInterrupt`` cleans up."""


def ended_by(signum: int) -> tuple[str, int]:
    """The one line and the exit code of a command that SIGINT (Ctrl-C) or SIGTERM
    ended before it wrote anything."""
    if signum == signal.SIGINT:
        return "freeswing: interrupted; nothing was written", EXIT_INTERRUPTED
    return "freeswing: terminated; nothing was written", EXIT_TERMINATED


def _quit_now(signum, frame):
    line, code = ended_by(signum)
    os.write(2, f"{line}\n".encode())
    os._exit(code)


def _raise_terminated(signum, frame):
    raise Terminated()


def while_loading() -> None:
    """Ctrl-C and SIGTERM end the process at once (nothing is written yet)."""
    signal.signal(signal.SIGINT, _quit_now)
    signal.signal(signal.SIGTERM, _quit_now)


def while_running() -> None:
    """Ctrl-C raises KeyboardInterrupt, SIGTERM raises Terminated."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _raise_terminated)


def after_running() -> None:
    """The command is done: Ctrl-C and SIGTERM are ignored while the interpreter exits."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def reraise_interrupt(error: BaseException) -> None:
    """Raises the Ctrl-C (or SIGTERM) that a C++ solver wrapped into ``error``, if it holds one.

    A signal that lands in a Python cost or constraint while SNOPT evaluates it comes
    back as RuntimeError("Exception while evaluating SNOPT costs and constraints:
    'KeyboardInterrupt: ...'"); the command must see the interrupt, not a failure.
    """
    text = str(error)
    if "'Terminated" in text or " Terminated:" in text:
        raise Terminated() from None
    if "KeyboardInterrupt" in text:
        raise KeyboardInterrupt() from None


@contextlib.contextmanager
def held():
    """A second Ctrl-C or SIGTERM while a command saves what an interrupt left is held.

    The first interrupt's clean-up (closing a sweep's cluster, writing its finished
    rows) takes seconds; a second signal then would lose those rows and say
    "nothing was written" beside a folder that holds an older checkpoint. Inside,
    both signals are noted and dropped; the handlers are restored at the end.
    """
    with _handled(lambda signum, frame: None):
        yield


@contextlib.contextmanager
def _handled(handler):
    """SIGINT and SIGTERM go to ``handler`` inside; yields the handlers they had, which
    are restored at the end."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for signum in saved:
        signal.signal(signum, handler)
    try:
        yield saved
    finally:
        for signum, before in saved.items():
            signal.signal(signum, before)


@contextlib.contextmanager
def deferred():
    """A Ctrl-C or SIGTERM inside waits for the block's end (a few file operations that
    must not be cut in two: a staging folder made and known, or removed), then ends it
    as it would have: KeyboardInterrupt or Terminated. Outside the main thread (where
    no handler can be set) the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    with _handled(lambda signum, frame: caught.append(signum)) as saved:
        yield
    if caught:
        handler = saved[caught[0]]
        if callable(handler):
            handler(caught[0], None)
        elif handler == signal.SIG_DFL:  # what the signal would have done: end the process
            os.kill(os.getpid(), caught[0])
