"""Where the native engine keeps its compiled kernels, and the line that announces a compilation.

**The folder.** numba's default cache sits next to the sources (``__pycache__``), which an installed
package may not be allowed to write. The kernels of :mod:`fiberdem.engines._kernels` are cached in

    <root>/fiberdem-<version>-<key>/

where ``<root>`` is ``$NUMBA_CACHE_DIR`` when it is set (numba's own setting, for every numba user of
a machine or a cluster), else the per-user cache folder ``$XDG_CACHE_HOME/fiberdem`` (default
``~/.cache/fiberdem``), and ``<key>`` hashes the sources of every function that is compiled
(``_kernels.py`` and ``physics.py``). numba itself invalidates a cached function when its own source
file changes, but not when a function it calls from another file does (a changed force law in
``physics.py``): with the key, an upgrade or an edit of either file gets a new, empty folder, and the
kernels are compiled again instead of a stale copy being used. Old folders are left in place (another
install may still use them); delete ``<root>`` to reclaim them.

**How the folder is set.** No environment variable is read at import time beyond numba's own, and
none is written: :func:`relocate` sets ``numba.config.CACHE_DIR`` to the folder only while it
re-creates the on-disk cache of each kernel of ``_kernels.py`` (``Dispatcher.enable_caching``: the
cache locator reads the setting once, when it is made), and restores the previous value right after,
so every other numba function of the process keeps numba's default. If the folder cannot be made
(a read-only home), the kernels keep numba's default locations.

**The announcement.** :func:`announce_compilation` listens to numba's ``numba:compile`` event, which
numba raises only when a function is really compiled (not when it is loaded from the cache): the
first one prints one line on stderr, such as ``fiberdem: compiling the chain kernels of the native
engine (first run only, about 20 s)``, before the compilation starts.
"""

from __future__ import annotations

import hashlib
import os
import sys
from contextlib import contextmanager
from pathlib import Path

from numba.core import event

from .. import __version__

#: Seconds each path takes to compile alone, for the announcement: CPU seconds measured with an
#: empty cache folder on the development machine (chain 24, rigid 12, general 17).
COMPILE_S = {"chain": 25, "rigid": 12, "general": 17}

#: The modules whose functions the kernels compile (the key of the cache folder).
SOURCES = ("engines/_kernels.py", "physics.py")


def cache_root() -> Path:
    """``$NUMBA_CACHE_DIR`` (as numba read it) or the per-user cache folder of fiberdem."""
    import numba

    if numba.config.CACHE_DIR:
        return Path(numba.config.CACHE_DIR)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg) / "fiberdem" if xdg else Path.home() / ".cache" / "fiberdem"


def source_key(package: Path | None = None) -> str:
    """12 hex digits of the SHA-256 of the compiled sources (:data:`SOURCES` in ``package``, by
    default this fiberdem)."""
    package = Path(__file__).resolve().parent.parent if package is None else Path(package)
    h = hashlib.sha256()
    for name in SOURCES:
        h.update(name.encode())
        h.update((package / name).read_bytes())
    return h.hexdigest()[:12]


def cache_dir() -> Path:
    """The folder of this version's compiled kernels (see the module docstring)."""
    return cache_root() / f"fiberdem-{__version__}-{source_key()}"


def relocate(dispatchers) -> Path | None:
    """Point the on-disk cache of each numba dispatcher in ``dispatchers`` to :func:`cache_dir`;
    returns the folder, or None when it cannot be made (the dispatchers keep numba's default)."""
    import numba

    try:
        folder = cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(folder)
    try:
        for dispatcher in dispatchers:
            dispatcher.enable_caching()
    finally:
        numba.config.CACHE_DIR = previous
    return folder


class _Announcer(event.Listener):
    """A numba event listener that prints the announcement at the first compilation."""

    def __init__(self, kernel: str, stream):
        super().__init__()
        self.kernel = kernel
        self.stream = stream
        self.compiled = 0

    def on_start(self, event) -> None:
        if self.compiled == 0:
            about = COMPILE_S.get(self.kernel)
            print(f"fiberdem: compiling the {self.kernel} kernels of the native engine (first run only"
                  + (f", about {about} s)" if about else ")"), file=self.stream, flush=True)
        self.compiled += 1

    def on_end(self, event) -> None:
        pass


@contextmanager
def announce_compilation(kernel: str, stream=None):
    """Within the block, the first numba compilation prints one line on ``stream`` (stderr) naming
    ``kernel`` (``"chain"``, ``"rigid"``, ``"general"``); yields the listener (its ``compiled``
    counts the functions compiled)."""
    listener = _Announcer(kernel, sys.stderr if stream is None else stream)
    with event.install_listener("numba:compile", listener):
        yield listener
