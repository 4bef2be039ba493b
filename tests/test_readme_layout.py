"""README's "Layout" section and the docs name the tree as it is (issue 10, "Must show").

* every module of every package folder is named in that folder's Layout entry, every
  folder of the package has an entry, and every path the section names exists;
* every ``mkmquad/...`` file and ``mkmquad.x.y`` module the docs and the README cite exists.
"""

from __future__ import annotations

import importlib.util
import re

from tests.conftest import ROOT

PACKAGE = ROOT / "mkmquad"


def layout_entries() -> dict[str, str]:
    """Path at the start of a Layout line -> the text of that entry (continuation lines too)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    entries, current = {}, None
    for line in block.splitlines():
        if not line.strip():
            continue
        if not line.startswith(" "):
            current, _, rest = line.partition(" ")
            entries[current] = rest
        else:
            entries[current] += " " + line.strip()
    return entries


def _modules(folder) -> set[str]:
    """Module names of a package folder: its files and its subpackages (and their modules)."""
    out = {p.stem for p in folder.glob("*.py") if p.stem != "__init__"}
    for sub in folder.iterdir():
        if (sub / "__init__.py").exists():
            out |= {sub.name} | _modules(sub)
    return out


def test_every_module_is_in_its_folders_layout_entry():
    entries = layout_entries()
    missing = {}
    for folder in sorted(p for p in PACKAGE.iterdir() if (p / "__init__.py").exists()):
        key = f"mkmquad/{folder.name}/"
        assert key in entries, f"README Layout has no entry {key}"
        words = set(re.findall(r"[A-Za-z_]\w*", entries[key]))
        gone = sorted(_modules(folder) - words)
        if gone:
            missing[key] = gone
    assert not missing, f"modules the README Layout does not name: {missing}"


def test_every_path_of_the_layout_exists():
    for path in layout_entries():
        assert (ROOT / path).exists(), path


def test_the_layout_check_sees_a_missing_module(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    for f in ("__init__.py", "a.py", "b.py", "sub/__init__.py", "sub/c.py"):
        (pkg / f).write_text("")
    assert _modules(pkg) == {"a", "b", "sub", "c"}


CITED_FILE = re.compile(r"(?<![\w/.])(mkmquad/[\w/]+\.py)")
CITED_MODULE = re.compile(r"(?<![\w/.])(mkmquad(?:\.[a-z_]\w*)+)")


def _exists(dotted: str) -> bool:
    """A module, or a name in one (``mkmquad.core.vocabulary.LEG_ROLES``)."""
    parts = dotted.split(".")
    for n in range(len(parts), 1, -1):
        mod = ".".join(parts[:n])
        try:
            found = importlib.util.find_spec(mod) is not None
        except ModuleNotFoundError:  # a name below a module, not a submodule
            found = False
        if found:
            if n == len(parts):
                return True
            obj = importlib.import_module(mod)
            for attr in parts[n:]:
                if not hasattr(obj, attr):
                    return False
                obj = getattr(obj, attr)
            return True
    return False


def test_the_files_and_modules_the_docs_cite_exist():
    bad = []
    for path in sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            bad += [f"{path.name}:{i}: {f}" for f in CITED_FILE.findall(line) if not (ROOT / f).exists()]
            bad += [f"{path.name}:{i}: {m}" for m in CITED_MODULE.findall(line) if not _exists(m.rstrip("."))]
    assert not bad, bad
