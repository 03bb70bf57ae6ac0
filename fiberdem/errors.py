"""Exceptions, by phase (the model is ASE's ``calculators/calculator.py`` and HOOMD-blue's ``error.py``).

- :class:`ParameterError` (and its subclass :class:`SceneError`): bad input, raised *before* a run.
- :class:`InstabilityError`: the native integration went unstable *during* a run.
- :class:`EngineError`, :class:`EngineNotFoundError`: an external engine failed or is missing.
- :class:`OutputError`: an engine's output could not be read *after* a run.

Every message is one line that names the parameter (or engine), the allowed range and the value
received, and says what to do. The command line prints ``str(error)`` and exits non-zero; a
traceback is shown only for bugs, never for these.
"""

from __future__ import annotations


def shown(text) -> str:
    """``text`` as a message may echo it: unchanged when every character is printable, else quoted
    repr-style (``'a\\nb'``), so that a key, a title or a file name with a line break or an escape
    sequence neither forges a second line nor reaches the terminal as a control sequence."""
    text = str(text)
    return text if text.isprintable() else repr(text)


def one_line(text) -> str:
    """``text`` on one printable line: every character that is not printable as its escape (the
    last guard of what the command line prints)."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in str(text))


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (``fiberdem`` raises it in its main thread): everything a Ctrl-C stops is
    stopped the same way (an engine's process group killed), and the command exits 143."""

    exit_code = 128 + 15


class FiberdemError(Exception):
    """Base of every error a user can cause or an engine can report."""

    exit_code = 2


class ParameterError(FiberdemError, ValueError):
    """A parameter is outside its allowed range (raised before any run).

    Parameters
    ----------
    name : str
        The parameter's name as the user spells it (``n_particles``, ``dt``, ...).
    value : object
        The value received.
    allowed : str
        The allowed range in words, for example ``"an integer >= 3"``.
    hint : str, optional
        What to do instead.
    """

    def __init__(self, name: str, value, allowed: str, hint: str = ""):
        self.name = name
        self.value = value
        self.allowed = allowed
        msg = f"`{shown(name)}` = {value!r} is not allowed: expected {allowed}"
        if hint:
            msg += f"; {hint}"
        super().__init__(msg)


def engine_list(text, option: str = "--engines"):
    """The engine names of a comma-separated option (None: the option was not given, every engine);
    an empty list (``--engines ''``, ``--engines ,``) is refused, not read as every engine."""
    if text is None:
        return None
    names = [e.strip() for e in str(text).split(",") if e.strip()]
    if not names:
        raise ParameterError(option, text, "a comma-separated list of engine names (leave the option out for "
                             "every engine)")
    return names


class SceneError(ParameterError):
    """A scene field is invalid (raised by :meth:`fiberdem.scene.Scene.validate`)."""


class UnknownNameError(FiberdemError, KeyError):
    """An unknown benchmark, engine or parameter name."""

    def __init__(self, kind: str, name: str, known):
        self.kind, self.name = kind, name
        known = sorted(known)
        msg = f"unknown {kind} `{shown(name)}`: expected one of {', '.join(shown(k) for k in known)}"
        import difflib

        close = difflib.get_close_matches(name, known, n=1)
        if close:
            msg += f" (perhaps you meant `{shown(close[0])}`?)"
        super().__init__(msg)

    def __str__(self):  # KeyError would quote the message
        return self.args[0]


class InstabilityError(FiberdemError, RuntimeError):
    """The integration went unstable: a non-finite state or energy growing without bound.

    Attributes ``dt`` (the step used, s), ``dt_stable`` (a step that is stable for this scene, s),
    ``step`` (the step at which the instability was seen) and ``reason``.
    """

    exit_code = 3

    def __init__(self, dt: float, dt_stable: float, step: int, reason: str):
        self.dt, self.dt_stable, self.step, self.reason = dt, dt_stable, step, reason
        super().__init__(
            f"the run went unstable at step {step} ({reason}) with `dt` = {dt:.4g} s; "
            f"a stable step for this scene is dt <= {dt_stable:.4g} s: use a smaller dt or dt_fraction"
        )


class EngineNotFoundError(FiberdemError):
    """An external engine is not installed."""

    exit_code = 4


class EngineError(FiberdemError, RuntimeError):
    """An external engine failed during a run; the message quotes its error line.

    Attribute ``run_dir`` is the kept folder with the input and the log.
    """

    exit_code = 5

    def __init__(self, engine: str, quote: str, run_dir=None):
        self.engine, self.quote, self.run_dir = engine, quote, run_dir
        where = f" (run folder kept: {run_dir})" if run_dir else ""
        super().__init__(f"{engine} failed: {quote}{where}")


class OutputError(FiberdemError, RuntimeError):
    """An engine's output is missing, truncated or unreadable. Attribute ``run_dir``: the kept run
    folder, when the engine's run named it."""

    exit_code = 6
    run_dir = None


#: The exit statuses of ``fiberdem`` (``fiberdem --help`` and docs/bad-input.md list them).
EXIT_CODES = (
    (0, "success"),
    (1, "`compare`: an engine deviates or failed; `study run`, `stability`: a case raised an unexpected exception"),
    (2, "bad input (ParameterError, SceneError): one line naming the parameter, its range and the value"),
    (3, "the run went unstable (InstabilityError): the line names a stable dt"),
    (4, "an engine is not installed (EngineNotFoundError): the line names its install command"),
    (5, "an engine failed (EngineError): its error line, or its time limit, and the kept run folder"),
    (6, "an engine's output is missing, truncated or unreadable (OutputError)"),
    (130, "interrupted (Ctrl-C); 143: terminated (SIGTERM); engines stopped with fiberdem"),
)


def exit_codes_text() -> str:
    """:data:`EXIT_CODES` as the lines ``fiberdem --help`` ends with."""
    return "exit status:\n" + "\n".join(f"  {code:<4} {what}" for code, what in EXIT_CODES)

