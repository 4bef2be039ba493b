"""One error type with fields, and warnings.

Every error a user can trigger with bad input is a :class:`MkmquadError`, with the fields of
ufbx's ``ufbx_error``: ``kind`` (what sort of failure), ``path`` (the file), ``where`` (line
or frame), ``expected`` and ``found``, and a short ``message``.  Errors carry facts; the
hints that name command-line options are added by the CLI.  The one line printed on stderr
is built by :func:`mkmquad.commands.error_line`.

``FormatError``, ``ValidationError``, ``RigError`` and ``S4DVersionError`` are the same type
with the ``kind`` preset (``format``, ``invalid``, ``rig``, ``version``): they keep the
raise sites short and let callers catch one kind.
"""

from __future__ import annotations

import warnings

#: the kinds of error
KINDS = ("format", "invalid", "rig", "version", "missing_dependency", "io")


class MkmquadError(Exception):
    """An error mkmquad raises on purpose (bad input, unreadable file, unmappable rig ...).

    Parameters
    ----------
    message : str
        What went wrong, in a few words.
    kind : str
        One of :data:`KINDS`.
    path : str or path-like, optional
        The file concerned.
    line : int, optional
        1-based line number in a text file.
    frame : int, optional
        0-based frame index.
    expected, found : str, optional
        What was expected at that place and what was found instead.
    option : str, optional
        The parameter at fault (``"height"``): the CLI names its option.
    hint : str, optional
        What would help (``"fps"``: give the frame rate; ``"role_map"``: give a role map).

    Attributes
    ----------
    kind, path, message, line, frame, expected, found
    where : str or None
        ``"line N"`` or ``"frame N"`` (both when both are known).
    """

    kind = "invalid"

    def __init__(self, message, *, kind=None, path=None, line=None, frame=None, expected=None, found=None,
                 option=None, hint=None):
        if kind is not None:
            self.kind = kind
        #: the parameter at fault (``"height"``) and what would help (``"fps"``, ``"role_map"``):
        #: facts, which the CLI turns into option names (commands.result)
        self.option = option
        self.hint = hint
        self.path = str(path) if path is not None else None
        self.message = str(message)
        self.line = line
        self.frame = frame
        self.expected = expected
        self.found = found
        super().__init__(self.text())

    @property
    def where(self) -> str | None:
        parts = ([f"line {self.line}"] if self.line is not None else []) + (
            [f"frame {self.frame}"] if self.frame is not None else [])
        return ", ".join(parts) or None

    def text(self, options: dict | None = None) -> str:
        """``PATH[:LINE]: [OPTION: ]MESSAGE [at frame F] [(expected E, found X)]``.

        ``options`` maps a parameter (``option``) to a format of the message with it
        (``"--height: {message}"``): how a front end spells its options; by default the
        parameter's own name, ``"height: {message}"``.
        """
        parts = []
        message = self.message
        if self.option is not None:
            message = (options or {}).get(self.option, "{option}: {message}").format(
                option=self.option, message=message)
        if self.path is not None:
            head = self.path + (f":{self.line}" if self.line is not None else "")
            parts.append(f"{head}: {message}")
        else:
            parts.append(message)
        if self.frame is not None:
            parts.append(f"at frame {self.frame}")
        if self.expected is not None or self.found is not None:
            parts.append(f"(expected {self.expected}, found {self.found})")
        return " ".join(parts)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "path": self.path, "where": self.where, "message": self.message,
                "expected": self.expected, "found": self.found}


class FormatError(MkmquadError):
    """A file could not be read (``kind="format"``): ``FormatError(path, message, ...)``."""

    kind = "format"

    def __init__(self, path, message, *, line=None, frame=None, expected=None, found=None, option=None,
                 hint=None):
        super().__init__(message, path=path if path is not None else "<input>", line=line, frame=frame,
                         expected=expected, found=found, option=option, hint=hint)


class ValidationError(MkmquadError):
    """Arrays or parameters that do not satisfy a documented requirement (``kind="invalid"``)."""

    kind = "invalid"


class RigError(MkmquadError):
    """The skeleton cannot be mapped to the quadruped roles (``kind="rig"``)."""

    kind = "rig"


class S4DVersionError(MkmquadError):
    """An S4D file of an unknown format or version (``kind="version"``)."""

    kind = "version"


class Notice(str):
    """A warning of a result (``Motion.warnings``, ``LocomotionPattern.warnings`` ...).

    The text states facts; ``hint`` names what would help, as :class:`MkmquadError`'s does
    (``"up"``: check the up axis), and a front end phrases it (the CLI: ``commands.result``).
    """

    hint = None

    def __new__(cls, text, hint=None):
        self = super().__new__(cls, text)
        self.hint = hint
        return self

    def __reduce__(self):  # batch workers send results between processes
        return (Notice, (str(self), self.hint))


class MkmquadWarning(UserWarning):
    """A recoverable oddity in the input; the result is still usable."""


def warn(message: str, collected: list | None = None) -> None:
    """Record a warning on ``collected`` (when given) and emit it as a MkmquadWarning."""
    if collected is not None:
        collected.append(message)
    warnings.warn(message, MkmquadWarning, stacklevel=3)
