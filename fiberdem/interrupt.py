"""SIGTERM during a long compiled call: the process still stops at once, with its one line.

Python runs a signal's handler only between bytecodes of the main thread, and a numba function holds
the main thread for its whole call: a native run's stepping kernel or a reference solve can last
minutes, during which the command line's SIGTERM handler (:func:`fiberdem.cli.main`, which raises
:class:`~fiberdem.errors.Terminated`) would wait. :func:`compiled_call` wraps such a call: while it
runs, SIGTERM's action is a C handler (:mod:`fiberdem._sigterm_handler`) that writes the command
line's line on standard error and exits with status 143 at once (``_exit``; no Python clean-up is
needed there: an external engine's guard kills its engine when this process ends, see
:func:`fiberdem.engines.base.run_limited`); after the call the previous action is put back as it
was (``sigaction``, flags and mask included). Only a process that :func:`arm` armed does this (the
command line's, on Linux); elsewhere (a study worker, a library caller) :func:`compiled_call` does
nothing.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

_ARMED_PID: int | None = None
#: bytes of a ``struct sigaction`` and more (152 on x86-64 and aarch64 glibc; ``sa_handler`` first)
_SIGACTION_BYTES = 512
_HANDLER = None


def arm() -> None:
    """Let :func:`compiled_call` stop this process on SIGTERM (the command line, while its SIGTERM
    handler is installed)."""
    global _ARMED_PID
    _ARMED_PID = os.getpid()


def disarm() -> None:
    global _ARMED_PID
    _ARMED_PID = None


def _address() -> int:
    global _HANDLER
    if _HANDLER is None:
        from ._sigterm_handler import handler

        _HANDLER = handler.address
    return _HANDLER


@contextlib.contextmanager
def compiled_call():
    """Around a long numba call: SIGTERM ends the process at once with the command line's line and
    status 143 (see the module docstring); a no-op unless :func:`arm`-ed in this process on Linux."""
    if _ARMED_PID != os.getpid() or not sys.platform.startswith("linux") or \
            not callable(signal.getsignal(signal.SIGTERM)):  # ignored (exiting) or at its default
        yield
        return
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    old = ctypes.create_string_buffer(_SIGACTION_BYTES)
    if libc.sigaction(signal.SIGTERM, None, old) != 0:
        yield
        return
    new = ctypes.create_string_buffer(old.raw, _SIGACTION_BYTES)
    ctypes.memmove(new, ctypes.byref(ctypes.c_void_p(_address())), ctypes.sizeof(ctypes.c_void_p))
    installed = libc.sigaction(signal.SIGTERM, new, None) == 0
    try:
        yield
    finally:
        if installed:
            libc.sigaction(signal.SIGTERM, old, None)
