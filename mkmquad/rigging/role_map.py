"""The TOML role map (``--map``): roles given by name, checked against the skeleton (``docs/rig.md``).
"""

from __future__ import annotations

import difflib
import os
import re


from mkmquad.core.vocabulary import (FEET, FORE, HIND, LEG_ROLES, OPTIONAL_LEG_ROLES, OPTIONAL_SPINE_ROLES,
                                     ROLE_NAMES, ROLE_OF_NAME, SPINE_ROLES)
from mkmquad.errors import RigError


# =========================================================================== role map (TOML)

_TOML_LINE_RE = re.compile(r"at line (\d+)")


def load_role_map(path) -> dict:
    """Read a TOML role map (format in ``docs/rig.md`` and the CLI contract).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    dict
        ``{"spine": {role: name}, "legs": {foot: {leg role: name}}, "source": path,
        "lines": {"spine.pelvis": line, "legs.LF.distal": line, ...}}``; the file's anatomical
        names (``wrist``, ``ankle`` ...) are read into the leg roles of ``LEG_ROLES``.  An empty string
        for an optional role (``phalanx``, ``tail_tip``) means "this skeleton has none".
        Joint names are checked against the skeleton by :func:`map_quadruped`.

    Raises
    ------
    RigError
        Unreadable file, bad TOML (with the line), unknown section or role, a value that
        is not a string.  Every message starts with ``<file>[:<line>]:``.
    """
    src = os.fspath(path)
    doc, text = _read_toml(src)
    f = _MapFile(src, text.splitlines())
    out = {"spine": {}, "legs": {}, "source": src, "lines": {}}
    for sec in doc:
        if sec not in ("spine", "legs"):
            f.fail(f"unknown section [{sec}]; expected [spine] and [legs.LF] [legs.RF] [legs.LH] [legs.RH]",
                   sec)
    spine = doc.get("spine", {})
    if not isinstance(spine, dict):
        f.fail(f"expected a [spine] table, found a {type(spine).__name__}")
    for role, value in spine.items():
        if role not in SPINE_ROLES:
            f.fail(f"[spine] unknown role {role!r}; expected one of {', '.join(SPINE_ROLES)}", "spine", role)
        f.check_value(value, "spine", role, role in OPTIONAL_SPINE_ROLES)
        out["spine"][role] = value
        out["lines"][f"spine.{role}"] = f.line_of("spine", role)
    legs = doc.get("legs", {})
    if not isinstance(legs, dict):
        f.fail(f"expected [legs.LF] ... tables, found legs = {legs!r}")
    for foot, roles in legs.items():
        out["legs"][foot] = _read_leg(f, foot, roles, out["lines"])
    return out


def _read_toml(src):
    """``(document, text)`` of a TOML file, or a RigError naming the file (and line)."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        with open(src, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise RigError(f"{src}: cannot read the role map: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise RigError(f"{src}:{line}: role map: expected UTF-8 text, found undecodable bytes") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        m = _TOML_LINE_RE.search(str(exc))
        where = f"{src}:{m.group(1)}" if m else src
        raise RigError(f"{where}: role map: expected TOML, found a syntax error: {exc}") from None


class _MapFile:
    """A role map's lines, to name the line of a section or key in an error."""

    def __init__(self, src, lines):
        self.src, self.lines = src, lines

    def line_of(self, section, key=None):
        # tomllib gives no positions for valid documents: find the header / key by text.
        head = re.compile(r"^\s*\[\s*" + r"\s*\.\s*".join(re.escape(s) for s in section.split(".")) + r"\s*\]")
        start = next((i for i, ln in enumerate(self.lines) if head.match(ln)), None)
        if key is None:
            return None if start is None else start + 1
        kre = re.compile(r"^\s*[\"']?" + re.escape(key) + r"[\"']?\s*=")
        for i in range(start + 1 if start is not None else 0, len(self.lines)):
            if start is not None and self.lines[i].lstrip().startswith("["):
                break
            if kre.match(self.lines[i]):
                return i + 1
        return None

    def fail(self, msg, section=None, key=None):
        ln = self.line_of(section, key) if section else None
        raise RigError(f"{self.src}{':' + str(ln) if ln else ''}: role map: {msg}")

    def check_value(self, value, section, role, optional):
        if not isinstance(value, str):
            self.fail(f"[{section}] {role}: expected a joint name (a string), found {value!r}", section, role)
        if not value and not optional:
            self.fail(f"[{section}] {role}: expected a joint name, found an empty string "
                      f"(only optional roles may be empty)", section, role)


def _read_leg(f, foot, roles, lines) -> dict:
    """One ``[legs.FOOT]`` table: anatomical names -> ``{leg role: joint name}``."""
    if foot not in FEET:
        f.fail(f"unknown section [legs.{foot}]; expected one of {', '.join('legs.' + g for g in FEET)}",
               f"legs.{foot}")
    if not isinstance(roles, dict):
        f.fail(f"[legs] {foot}: expected a [legs.{foot}] table, found a {type(roles).__name__}", "legs", foot)
    out = {}
    words = ROLE_OF_NAME[foot]
    for name, value in roles.items():
        if name not in words:
            other = ROLE_OF_NAME[HIND[0] if foot in FORE else FORE[0]]
            hint = (f" ({name!r} is a {'hind' if foot in FORE else 'fore'}-leg role)"
                    if name in other else "")
            f.fail(f"[legs.{foot}] unknown role {name!r}; expected one of {', '.join(words)}{hint}",
                   f"legs.{foot}", name)
        role = words[name]
        f.check_value(value, f"legs.{foot}", name, role in OPTIONAL_LEG_ROLES)
        out[role] = value
        lines[f"legs.{foot}.{role}"] = f.line_of(f"legs.{foot}", name)
    return out


def _validate_map(skel, role_map) -> dict:
    """Joint names of a role map exist in the skeleton (RigError naming file, line, joint)."""
    src = role_map.get("source", "<role map>")
    lines = role_map.get("lines", {})
    names = skel.names

    def check(section, role, value, where):
        if value == "" or value in names:
            return
        close = difflib.get_close_matches(value, names, n=3, cutoff=0.6)
        ln = lines.get(where)
        hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
        raise RigError(f"{src}{':' + str(ln) if ln else ''}: role map: [{section}] {role} = {value!r}: "
                       f"expected a joint of the skeleton, found none with that name{hint}")

    spine = dict(role_map.get("spine", {}))
    for role, value in spine.items():
        if role not in SPINE_ROLES:
            raise RigError(f"{src}: role map: [spine] unknown role {role!r}; expected one of {', '.join(SPINE_ROLES)}")
        check("spine", role, value, f"spine.{role}")
    legs = {}
    for foot, roles in dict(role_map.get("legs", {})).items():
        if foot not in FEET:
            raise RigError(f"{src}: role map: unknown leg {foot!r}; expected one of {' '.join(FEET)}")
        legs[foot] = {}
        for role, value in roles.items():
            if role not in LEG_ROLES:
                raise RigError(f"{src}: role map: [legs.{foot}] unknown role {role!r}; "
                               f"expected one of {', '.join(LEG_ROLES)}")
            check(f"legs.{foot}", ROLE_NAMES[foot][role], value, f"legs.{foot}.{role}")
            legs[foot][role] = value
    return {"spine": spine, "legs": legs, "source": src}
