"""docs/make_workspace_figures.py creates its --out directory and writes the figures there."""

from doc_scripts import load_script


def test_creates_a_missing_out_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    out = tmp_path / "not" / "there"
    assert (
        load_script("make_workspace_figures").main(["--resolution", "0.02", "--out", str(out)])
        == 0
    )
    names = sorted(p.name for p in out.iterdir())
    for short in ("strokes", "passive", "box"):
        for kind in ("3d", "slices", "parameters"):
            assert f"workspace_{short}_{kind}.png" in names
