"""docs/make_workspace_figures.py creates its --out directory and writes the figures there."""

import importlib.util
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "docs" / "make_workspace_figures.py"


def load_script():
    """Import the script as a module (without leaving a __pycache__ in docs/)."""
    spec = importlib.util.spec_from_file_location("make_workspace_figures", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    saved, sys.dont_write_bytecode = sys.dont_write_bytecode, True
    try:
        spec.loader.exec_module(module)
    finally:
        sys.dont_write_bytecode = saved
    return module


def test_creates_a_missing_out_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    out = tmp_path / "not" / "there"
    assert load_script().main(["--resolution", "0.02", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    for short in ("strokes", "passive", "box"):
        for kind in ("3d", "slices", "parameters"):
            assert f"workspace_{short}_{kind}.png" in names
