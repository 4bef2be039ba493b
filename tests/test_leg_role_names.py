"""Issue 10, item 3: one name per leg role inside the code.

Inside mkmquad the leg roles are ``core.vocabulary.LEG_ROLES``; an anatomical name as a
string of its own (``"wrist"``, ``"hip"`` ...) may only stand at an edge, in the modules
listed here with the reason.
"""

from __future__ import annotations

import ast

from mkmquad.core.vocabulary import FEET, LEG_ROLES, ROLE_NAMES, ROLE_OF_NAME
from tests.conftest import ROOT

ANATOMICAL = {"shoulder", "elbow", "wrist", "hip", "knee", "ankle"}

#: module -> why anatomical names stand there
EDGES = {
    "core/vocabulary.py": "ROLE_NAMES, the one table of the anatomical names",
    "rigging/names.py": "words parsed from joint names",
    "rigging/nubs.py": "words parsed from joint names",
    "normalized/s4d.py": "the column names S4D files were written with",
    "synth/generate.py": "keys of the .expected.json document",
}


def anatomical_strings() -> set:
    found = set()
    package = ROOT / "mkmquad"
    for path in sorted(package.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and node.value in ANATOMICAL:
                found.add(path.relative_to(package).as_posix())
    return found


def test_anatomical_names_only_at_the_edges():
    inside = anatomical_strings() - set(EDGES)
    assert not inside, f"anatomical leg-role names inside the code (use LEG_ROLES): {sorted(inside)}"


def test_the_edge_table_is_one_to_one():
    for foot in FEET:
        assert tuple(ROLE_NAMES[foot]) == LEG_ROLES
        assert {ROLE_OF_NAME[foot][n] for n in ROLE_NAMES[foot].values()} == set(LEG_ROLES)
    assert ROLE_NAMES["LF"]["distal"] == "wrist" and ROLE_NAMES["RH"]["distal"] == "ankle"
    assert ROLE_NAMES["RF"]["root"] == "shoulder" and ROLE_NAMES["LH"]["mid"] == "knee"
