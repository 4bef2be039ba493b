"""Commands start fast: heavy modules are imported only by the commands that need them."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.conftest import SAMPLES

HEAVY = ("scipy", "matplotlib", "h5py", "ufbx", "numba")


def _imported_after(args):
    code = ("import json, sys\nfrom mkmquad.cli import main\n"
            f"try:\n    main({args!r})\nexcept SystemExit:\n    pass\n"
            f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]), file=sys.stderr)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    return json.loads(res.stderr.strip().splitlines()[-1])


def test_help_imports_nothing_heavy():
    assert _imported_after(["--help"]) == []


def test_info_and_convert_on_bvh_import_nothing_heavy(tmp_path):
    assert _imported_after(["info", str(SAMPLES / "dog_trot.bvh")]) == []
    assert _imported_after(["convert", str(SAMPLES / "dog_trot.bvh"), "-o", str(tmp_path / "x.csv")]) == []
