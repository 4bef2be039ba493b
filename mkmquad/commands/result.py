"""The result of a command and the one stderr line of an error."""

from __future__ import annotations

from dataclasses import dataclass, field

from mkmquad.errors import MkmquadError, Notice

#: hint keys a library error or warning may carry (``exc.hint``, ``Notice.hint``) -> the words
#: the CLI adds after "; "; the library states facts, only these tables name command-line options
HINTS = {
    "fps": "pass --fps",
    "role_map": "give a role map with --map",
    "force_map": "give --map to force",
    "speed_or_froude": "give --speed or --froude",
    "strides_or_duration": "give --strides or --duration",
    "stride_period": "give --stride-period",
    "shorter_stance": "lower --speed, shorten --stride-period or lower --duty",
    "slower_or_period": "lower --speed (or give --stride-period)",
    "more_frames_per_stride": "raise --fps or --stride-period",
    "slower": "lower --speed",
    "joints": "pass --joints",
    "pattern": "give --pattern to impose one",
    "up": "check it and pass --up if it is wrong",
    "units": "check it and pass --units if it is wrong",
    "sliding": ("check the capture there (a paw that skids, or one the solve drags); decode keeps it on the "
                "ground, sliding as captured"),
}

#: library parameter (``exc.option``) -> how the error line names its option
OPTIONS = {
    "height": "--height: {message}",
    "speed": "--speed: {message}",
    "duty": "--duty: {message}",
    "phases": "--phases: {message}",
    "overrides": "--set {message}",
    "units": "--units: {message}",
    "up": "--up: {message}",
    "joints": "--joints: {message}",
    "contact_levels": "--contact-levels: {message}",
}


def phrase(warning) -> str:
    """A warning line as the CLI prints it: the library's facts and, for a
    :class:`~mkmquad.errors.Notice` with a ``hint``, what to do (``HINTS``)."""
    hint = HINTS.get(getattr(warning, "hint", None))
    return f"{warning}; {hint}" if hint else str(warning)


@dataclass
class CommandResult:
    """What a command did.

    Attributes
    ----------
    document : dict or None
        The JSON document (``--json``), the keys of docs/cli.md.
    outputs : tuple of str
        Files written (each complete: writes are atomic).
    summary : list of str
        The text report (stdout without ``--json``).
    warnings : list of str
        Recoverable oddities of the input, once each, in order.
    messages : list of str
        Progress lines for stderr after the warnings (``wrote ...``).
    """

    document: dict | None = None
    outputs: tuple = ()
    summary: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    messages: list = field(default_factory=list)

    def __post_init__(self):
        # the one place where warnings get their CLI wording, on stderr and in the document
        self.warnings = [phrase(w) for w in self.warnings]
        if isinstance(self.document, dict) and isinstance(self.document.get("warnings"), list):
            self.document["warnings"] = [phrase(w) for w in self.document["warnings"]]


def error_line(exc: BaseException) -> str:
    """The line the CLI prints on stderr for ``exc`` (without the newline).

    ``mkmquad: error: PATH[:LINE]: MESSAGE ...`` for an :class:`~mkmquad.errors.MkmquadError`
    (an error about arrays rather than a file is prefixed with the input it came from,
    ``exc.input``, set by the command), the file and the system's words for an ``OSError``,
    and ``mkmquad: internal error: ...`` for anything else (a bug).
    """
    if isinstance(exc, MkmquadError):
        text = phrase(Notice(exc.text(OPTIONS), exc.hint))
        src = getattr(exc, "input", None)
        # errors about arrays or a rig know no file: name the input they came from
        if src and exc.path is None and exc.kind in ("invalid", "rig") and src not in text:
            text = f"{src}: {text}"
        return f"mkmquad: error: {text}"
    if isinstance(exc, OSError):
        name = getattr(exc, "filename", None)
        return f"mkmquad: error: {name + ': ' if name else ''}{exc.strerror or exc}"
    return (f"mkmquad: internal error: {type(exc).__name__}: {exc} "
            "(set MKMQUAD_DEBUG=1 for a traceback, and please report it)")
