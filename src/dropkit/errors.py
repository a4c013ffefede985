"""Domain errors. The CLI catches :class:`DropkitError` once, prints one line, exits non-zero."""

from __future__ import annotations


class DropkitError(Exception):
    """Base class of every error dropkit reports to a user (one line, no traceback).

    Raised with one message: what is wrong, with the value and the limit.

    Attributes
    ----------
    exit_code : int
        The CLI's exit status for this error (1).

    Examples
    --------
    >>> from dropkit import DropkitError
    >>> from dropkit.errors import StoreError
    >>> try:
    ...     raise StoreError("store S not found")
    ... except DropkitError as exc:
    ...     print(f"{exc} (exit {exc.exit_code})")
    store S not found (exit 1)
    """

    exit_code: int = 1


class ReaderError(DropkitError):
    """A source file cannot be read: names the file and, where known, the line or token."""

    def __init__(self, path: object, problem: str, *, line: int | None = None) -> None:
        self.path = str(path)
        self.problem = problem
        self.line = line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")


class UnsupportedFormatError(ReaderError):
    """No registered reader recognises the file."""


class StoreError(DropkitError):
    """The store is missing, inconsistent, or asked for something it does not hold."""


class CatalogBusy(StoreError):
    """The store catalog's write lock was not granted within
    :data:`dropkit.store._catalog.BUSY_TIMEOUT_S`."""


class CampaignError(StoreError):
    """The store holds several campaigns and none was chosen, or the one named is not there
    (or a prefix names several)."""


class DependentsError(StoreError):
    """A change (``rm``, ``retag``) would touch recordings a saved result depends on."""


class QueryError(DropkitError):
    """A store query is not one read-only SQL statement, or the SQL engine refused it."""


class ManifestError(DropkitError):
    """A campaign manifest or criteria file is malformed."""


class AnalysisError(DropkitError):
    """DSP cannot proceed: no impact found, unequal windows, missing position, …"""


class ModelError(DropkitError):
    """Bad simulator parameters or a solver failure."""


class ReportError(DropkitError):
    """The report cannot be produced (missing section, broken template, …)."""


class OptionError(DropkitError, ValueError):
    """A setting or argument has a malformed or out-of-range value.

    ``setting`` names what the user gave (the library's argument name, e.g. ``"n"``); the CLI
    re-raises it under its flag with :meth:`renamed` so a message names what was typed. The
    message is ``f"{setting}{detail}"`` (``detail`` starts with the value or a colon).
    """

    def __init__(self, setting: str, detail: str) -> None:
        self.setting = setting
        self.detail = detail
        super().__init__(f"{setting}{detail}")

    def renamed(self, setting: str) -> OptionError:
        """The same error (same class) under another name, e.g. the CLI flag."""
        return type(self)(setting, self.detail)


class PluginError(DropkitError):
    """A plugin module cannot be imported or declares its entry wrongly."""


class UndecodableError(DropkitError):
    """One MCAP message that its decoder library refuses (cut short or garbled)."""


class StudyError(DropkitError):
    """A study cannot be specified or run (bad setting, unreachable scheduler, lost samples).

    A malformed setting raises its subclass :class:`StudyOptionError`, which names the setting;
    the CLI's exit status is that of every :class:`DropkitError`.

    Attributes
    ----------
    args : tuple of str
        ``(message,)``: one line saying what cannot be run or specified, and why.

    Examples
    --------
    >>> from dropkit import DropkitError
    >>> from dropkit.studies import MonteCarloSpec, StudyError
    >>> try:
    ...     MonteCarloSpec(n=0)
    ... except StudyError as exc:
    ...     print(f"{type(exc).__name__}: {exc} (exit {exc.exit_code})")
    ...     print(isinstance(exc, DropkitError), exc.setting)
    StudyOptionError: n 0: need at least one sample (exit 1)
    True n
    """


class StudyOptionError(StudyError, OptionError):
    """A study setting is malformed or out of range."""


class CalibrationError(DropkitError):
    """A calibration cannot be specified or run, or a calibration set is inconsistent."""


class CalibrationOptionError(CalibrationError, OptionError):
    """A calibration setting is malformed or out of range."""
