"""The C-level SIGTERM handler of :mod:`fiberdem.interrupt`, compiled by numba (cached on disk).

It runs in the signal's context, without the interpreter: it writes :data:`MESSAGE` on standard
error (``write(2)``) and ends the process with status 143 (``_exit(2)``, 128 + SIGTERM), both
async-signal-safe. Imported only when a compiled call is about to run (it imports numba)."""

import numpy as np
from numba import cfunc, types

#: the line the command line prints on SIGTERM (:func:`fiberdem.cli.main`), newline included
MESSAGE = b"fiberdem: terminated (SIGTERM): stopped, with every engine process it had started\n"
#: the exit status: 128 + SIGTERM, as :class:`fiberdem.errors.Terminated`
STATUS = 143

_write = types.ExternalFunction("write", types.intp(types.int32, types.voidptr, types.uintp))
_exit = types.ExternalFunction("_exit", types.void(types.int32))
_MSG = np.frombuffer(MESSAGE, np.uint8).copy()  # a constant of the compiled code


@cfunc(types.void(types.int32), cache=True)
def handler(signum):
    _write(2, _MSG.ctypes.data, _MSG.shape[0])
    _exit(STATUS)
