"""docs/make_figures.py still runs against the current model and writes sensible PNGs."""

import struct
import zlib

import numpy as np
import pytest
from doc_scripts import DOCS, load_script

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# name -> minimum (width, height) in pixels
EXPECTED = {
    "home_pose.png": (1200, 900),
    "workspace.png": (1200, 500),
    "trajectory_line.png": (1200, 600),
    "trajectory_limits.png": (1200, 800),
    "trajectory_knots.png": (1200, 900),
}


def png_header(path):
    """(width, height, bit depth, colour type) from the IHDR chunk.

    The PNG signature and the chunk's CRC are checked first.
    """
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path.name} is not a PNG (signature {data[:8]!r})"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13, f"{path.name}: first chunk is {kind!r}, not IHDR"
    body = data[16:29]
    (crc,) = struct.unpack(">I", data[29:33])
    assert zlib.crc32(kind + body) == crc, f"{path.name}: IHDR CRC mismatch"
    assert data[-12:] == b"\x00\x00\x00\x00IEND\xaeB`\x82", (
        f"{path.name}: no IEND chunk at the end (truncated?)"
    )
    width, height, depth, colour = struct.unpack(">IIBB", body[:10])
    return width, height, depth, colour


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    module = load_script("make_figures")
    assert module.main(["--out", str(out), "--samples", "40"]) == 0
    return out


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_png_is_valid_and_large_enough(figures, name):
    path = figures / name
    assert path.is_file(), f"make_figures.py did not write {name}"
    width, height, depth, colour = png_header(path)
    min_w, min_h = EXPECTED[name]
    assert width >= min_w and height >= min_h, f"{name} is only {width}x{height} px"
    assert width <= 4000 and height <= 4000, f"{name} is {width}x{height} px: unreasonably large"
    assert depth == 8 and colour in (2, 6), (
        f"{name}: unexpected bit depth {depth} / colour type {colour}"
    )
    assert 20_000 < path.stat().st_size < 5_000_000, f"{name}: {path.stat().st_size} bytes"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_png_is_not_blank(figures, name):
    """Something is drawn: many distinct colours, and a good share of non-white pixels."""
    from matplotlib.image import imread

    img = imread(figures / name)[..., :3]
    rgb = (img * 255).astype(np.uint32).reshape(-1, 3)
    packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]  # one int per colour: fast unique
    assert len(np.unique(packed)) > 50
    assert np.mean(img.min(axis=2) < 0.9) > 0.03, f"{name} is almost empty"


def test_only_option_writes_one_figure(tmp_path):
    module = load_script("make_figures")
    assert module.main(["--out", str(tmp_path), "--only", "home"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["home_pose.png"]


def test_committed_figures_exist():
    """The docs embed these files: they must be in docs/figures."""
    for name in EXPECTED:
        path = DOCS / "figures" / name
        assert path.is_file(), f"{path} missing: run python docs/make_figures.py"
        png_header(path)
