"""Repository hygiene the review asked for (issue 10, items 6, 10, 11), checked on the tree.

* no function over ``MAX_LINES`` lines, except the listed ones (a list that only shrinks:
  a new long function fails, and so does an entry that is no longer long);
* no citation of files outside the repository (the spec pages live outside; ``docs/`` is
  what the code cites);
* no test or helper loads code by path or edits ``sys.path`` (pytest's ``pythonpath`` puts
  the repository root on it, so ``tests.*``, ``bench.*`` and ``tools.*`` import by name);
* test helpers and benchmark-only code stay out of the package.
"""

from __future__ import annotations

import ast
import re

from tests.conftest import ROOT

PACKAGE = ROOT / "mkmquad"
MAX_LINES = 80

#: module path -> functions allowed over MAX_LINES: none left (an entry may only be removed;
#: a new long function fails).
LONG_ALLOWED: dict[str, set[str]] = {
}


def _functions(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node.name, node.end_lineno - node.lineno + 1


def long_functions() -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        names = {name for name, n in _functions(path) if n > MAX_LINES}
        if names:
            out[path.relative_to(ROOT).as_posix()] = names
    return out


def test_no_new_long_function():
    found = long_functions()
    new = {m: sorted(f - LONG_ALLOWED.get(m, set())) for m, f in found.items() if f - LONG_ALLOWED.get(m, set())}
    assert not new, f"functions over {MAX_LINES} lines: split them, {new}"


def test_the_allow_list_only_shrinks():
    found = long_functions()
    stale = {m: sorted(f - found.get(m, set())) for m, f in LONG_ALLOWED.items() if f - found.get(m, set())}
    assert not stale, f"no longer over {MAX_LINES} lines (or gone): remove from LONG_ALLOWED {stale}"


def test_the_line_count_sees_a_long_function(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("def f():\n" + "    x = 1\n" * MAX_LINES + "\n\ndef g():\n    pass\n")
    assert dict(_functions(p)) == {"f": MAX_LINES + 1, "g": 2}


#: references to the leadership pages kept outside the repository
OUTSIDE = re.compile(r"MKMQUAD\.md|MKMQUAD §|(?<![\w/])CLI\.md|ARCHITECTURE\.md|\.\./shared|shared/spec")


def _text_files():
    for folder in ("mkmquad", "docs", "tests", "bench", "tools"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in (".py", ".md", ".toml") and path != ROOT / "tests" / "test_hygiene.py":
                yield path
    yield ROOT / "README.md"


def test_no_citation_of_files_outside_the_repository():
    bad = [f"{p.relative_to(ROOT)}:{i}" for p in _text_files()
           for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if OUTSIDE.search(line)]
    assert not bad, bad


BY_PATH = re.compile(r"spec_from_file_location|sys\.path\.(insert|append)|runpy\.run_path")


def test_tests_import_by_name_never_by_path():
    # fixture generators run by hand (``if __name__ == "__main__"``) may set up sys.path
    texts = {p: p.read_text(encoding="utf-8") for p in (ROOT / "tests").rglob("*.py") if p.name != "test_hygiene.py"}
    bad = [p.relative_to(ROOT).as_posix() for p, text in texts.items()
           if BY_PATH.search(text) and '__name__ == "__main__"' not in text]
    assert not bad, bad


def test_test_helpers_and_benchmark_baselines_are_not_in_the_package():
    names = {p.stem for p in PACKAGE.rglob("*.py")}
    assert not names & {"testing", "fixtures", "conftest"}
    assert "speed_only_baseline" not in "".join(p.read_text(encoding="utf-8") for p in PACKAGE.rglob("*.py"))
