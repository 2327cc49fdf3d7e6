"""Clean stops: SIGINT / SIGTERM turned into a stop request honoured at the end of the current step."""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: the signals that stop a run cleanly (Ctrl-C, and what schedulers and `kill` send)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _say(text: str) -> None:
    """Write to stderr without Python's buffered streams (safe inside a signal handler)."""
    try:
        os.write(2, text.encode("utf-8", "replace"))
    except OSError:
        pass


STEP_MESSAGE = "stopping at the end of this step and saving the state (send it again to stop at once)"


@contextmanager
def stop_on_signals(request_stop: Callable[[str], None], message: str = STEP_MESSAGE) -> Iterator[None]:
    """While active, the first SIGINT or SIGTERM calls ``request_stop("interrupted by SIGINT")``
    and prints ``message`` (the run lets the step in progress finish); a second one raises
    KeyboardInterrupt at once.

    Outside the main thread (where Python cannot install handlers) it does nothing. The previous
    handlers are restored on exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received = []

    def handler(signum, frame):
        name = signal.Signals(signum).name
        received.append(name)
        if len(received) == 1:
            request_stop(f"interrupted by {name}")
            _say(f"\n{name} received: {message}\n")
        else:
            raise KeyboardInterrupt

    previous = {}
    try:
        for sig in STOP_SIGNALS:
            previous[sig] = signal.signal(sig, handler)
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
