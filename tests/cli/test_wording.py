"""Issue 10, item 4: the library states facts, the CLI names its options (commands/result.py).

* no string of the library outside ``cli/`` and ``commands/`` names a command-line option
  (docstrings aside), except the listed values;
* errors and warnings carry the parameter at fault (``option``) or what would help
  (``hint``), and the CLI's one table phrases them, on stderr and in a document's
  ``"warnings"``.
"""

from __future__ import annotations

import ast
import pickle
import re

import pytest

from mkmquad.commands.result import CommandResult, error_line, phrase
from mkmquad.errors import FormatError, Notice
from mkmquad.formats.tracks import read as read_tracks
from tests.conftest import ROOT

OPTION = re.compile(r"(?<![\w-])--[a-z][a-z-]+")

#: (module, option) pairs that stay: not CLI wording, or not this folder's to change
ALLOWED = {
    ("formats/fbx/protocol.py", "--worker"),   # the worker subprocess's own argv
    ("formats/fbx/worker.py", "--worker"),
    ("formats/fbx/worker.py", "--fps"),        # metadata value frame_rate_source (docs/fbx.md)
}


def _docstrings(tree):
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                yield first.value


def options_named_by_the_library() -> set:
    found = set()
    package = ROOT / "mkmquad"
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package).as_posix()
        if rel.startswith(("cli/", "commands/")):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docs = {id(d) for d in _docstrings(tree)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
                found |= {(rel, m) for m in OPTION.findall(node.value)}
    return found


def test_library_strings_name_no_command_line_option():
    extra = options_named_by_the_library() - ALLOWED
    assert not extra, f"CLI wording in the library (give the error an option= or hint=): {sorted(extra)}"


def test_the_scan_sees_an_option_in_an_f_string():
    tree = ast.parse('def f(x):\n    """Pass --doc."""\n    return f"{x}: give --pattern"\n')
    docs = {id(d) for d in _docstrings(tree)}
    hits = [m for node in ast.walk(tree) if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in docs for m in OPTION.findall(node.value)]
    assert hits == ["--pattern"]


def test_a_warning_is_phrased_once_on_stderr_and_in_the_document():
    w = Notice("a.bvh: the up axis guess 'y' was close (...)", hint="up")
    assert "--" not in w
    res = CommandResult({"warnings": [w, "plain"]}, (), [], [w, "plain"])
    line = "a.bvh: the up axis guess 'y' was close (...); check it and pass --up if it is wrong"
    assert res.warnings == [line, "plain"] and res.document["warnings"] == [line, "plain"]
    assert phrase(Notice("x", hint="no such hint")) == "x"


def test_a_notice_keeps_its_hint_across_processes():
    w = pickle.loads(pickle.dumps(Notice("uncertain", hint="pattern")))
    assert isinstance(w, Notice) and w.hint == "pattern" and phrase(w) == "uncertain; give --pattern to impose one"


def test_track_errors_carry_the_parameter_and_the_cli_names_the_option(tmp_path):
    p = tmp_path / "two.csv"
    p.write_text("0,0,0,1,0,0\n0,0,1,1,0,1\n")
    with pytest.raises(FormatError) as err:
        read_tracks(p, fps=30)
    assert "--" not in str(err.value) and err.value.hint == "joints"
    assert error_line(err.value).endswith("; pass --joints")
    with pytest.raises(FormatError) as err:
        read_tracks(p, joints=["a"], fps=30)
    assert "--" not in str(err.value) and err.value.option == "joints"
    assert error_line(err.value) == (f"mkmquad: error: {p}:1: --joints: column count does not match the joint "
                                     "names (expected 3 columns (1 joints x 3), found 6)")
