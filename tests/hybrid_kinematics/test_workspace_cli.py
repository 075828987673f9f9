"""hybrid_workspace end to end at a coarse resolution: files, JSON fields, mesh, cache, errors."""

import json
import subprocess

import numpy as np
import pytest
import trimesh
from ros_helpers import executable

REQUIRED = (
    "point",
    "constraints",
    "method",
    "resolution_m",
    "volume_l",
    "extents_m",
    "alpha_range",
    "beta_range",
    "h_range",
    "samples",
    "seconds",
)


def run(*args, timeout=240):
    return subprocess.run(
        [str(executable("hybrid_kinematics", "hybrid_workspace")), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    out = tmp_path_factory.mktemp("ws")
    cache = tmp_path_factory.mktemp("cache")
    args = ["--method", "both", "--resolution", "0.01", "--output", str(out)]
    first = run(*args, "--cache-dir", str(cache))
    second = run(*args, "--cache-dir", str(cache), "--no-figures")
    return out, first, second


def test_cli_writes_json_mesh_and_figures(both):
    out, first, _ = both
    assert first.returncode == 0, first.stderr
    data = json.loads((out / "workspace.json").read_text())
    for key in REQUIRED:
        assert key in data, key
    assert data["point"] == "S" and data["constraints"] == "strokes+passive"
    assert data["method"] == "both" and data["resolution_m"] == 0.01
    assert set(data["extents_m"]) == {"x", "y", "z"}
    assert all(len(v) == 2 and v[0] < v[1] for v in data["extents_m"].values())
    assert 16.0 < data["volume_l"] < 16.9
    assert data["alpha_range"][0] == pytest.approx(1.05, abs=0.02)
    agreement = data["agreement"]
    assert abs(agreement["volume_difference_percent"]) < 1.0
    assert 0.0 < agreement["hausdorff_m"] < 0.02
    assert set(data["methods"]) == {"sampling", "grid"}
    for name in ("boundary_sampling.ply", "boundary_grid.ply"):
        mesh = trimesh.load_mesh(out / name)
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert len(mesh.faces) == data["methods"][name[9:-4]]["mesh_faces"]
        assert 1e3 * abs(mesh.volume) == pytest.approx(
            data["methods"][name[9:-4]]["mesh_volume_l"], rel=1e-6
        )
    for name in ("workspace_3d.png", "workspace_slices.png", "workspace_parameters.png"):
        blob = (out / name).read_bytes()
        assert blob[:8] == b"\x89PNG\r\n\x1a\n" and len(blob) > 20_000, name


def test_cli_second_run_comes_from_the_cache(both):
    out, first, second = both
    assert second.returncode == 0, second.stderr
    assert "(cached: sampling, grid)" in second.stdout
    data = json.loads((out / "workspace.json").read_text())
    assert data["cache"]["hits"] == {"sampling": True, "grid": True}
    assert len(data["cache"]["keys"]["sampling"]) == 24


def test_cli_tool0_stl(tmp_path):
    res = run(
        "--point",
        "tool0",
        "--constraints",
        "strokes+passive+box",
        "--method",
        "grid",
        "--resolution",
        "0.012",
        "--tool-roll",
        "0.2",
        "--mesh-format",
        "stl",
        "--no-cache",
        "--no-figures",
        "--output",
        str(tmp_path),
    )
    assert res.returncode == 0, res.stderr
    mesh = trimesh.load_mesh(tmp_path / "boundary.stl")
    assert len(mesh.faces) > 1000
    data = json.loads((tmp_path / "workspace.json").read_text())
    assert data["tool_roll"] == 0.2 and data["point"] == "tool0"
    assert np.isfinite(data["volume_l"]) and data["volume_l"] > 1.0


@pytest.mark.parametrize(
    "args, message",
    [
        (["--point", "Q"], "invalid choice: 'Q'"),
        (["--constraints", "box"], "invalid choice: 'box'"),
        (["--resolution", "0"], "outside [0.0005, 0.05] m"),
        (["--resolution", "abc"], "not a number"),
        (["--method", "fast"], "invalid choice: 'fast'"),
        (["--tool-roll", "0.3"], "apply to --point tool0 only"),
    ],
)
def test_cli_bad_options_exit_2_with_a_message(args, message, tmp_path):
    res = run(*args, "--output", str(tmp_path), timeout=60)
    assert res.returncode == 2
    assert message in res.stderr


def test_cli_empty_set_exits_1(tmp_path):
    res = run("--point", "tool0", "--tool-roll", "3.5", "--output", str(tmp_path), "--no-cache")
    assert res.returncode == 1
    assert "tool_roll 3.5000 rad is outside its limits" in res.stderr


@pytest.mark.parametrize("option", ["--output", "--cache-dir"])
def test_cli_bad_directories_are_named_before_computing(option, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("")
    dirs = {"--output": str(tmp_path / "out"), "--cache-dir": str(tmp_path / "cache")}
    dirs[option] = str(afile)
    # At 0.5 mm a computation would take minutes: the answer must come before it.
    res = run(
        "--resolution",
        "0.0005",
        "--output",
        dirs["--output"],
        "--cache-dir",
        dirs["--cache-dir"],
        timeout=30,
    )
    assert res.returncode == 2
    assert (
        res.stderr.strip()
        == f"hybrid_workspace: error: {option} {afile}: exists and is not a directory"
    )
    nested = run("--output", str(afile / "sub"), "--no-cache", timeout=30)
    assert nested.returncode == 2
    assert "--output" in nested.stderr and "cannot create the directory" in nested.stderr


def test_cli_refuses_a_run_over_the_memory_budget(tmp_path):
    res = run(
        "--resolution",
        "0.002",
        "--max-memory",
        "200M",
        "--output",
        str(tmp_path),
        "--no-cache",
        timeout=60,
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("hybrid_workspace: error: --resolution 0.002 m needs about ")
    assert "GiB (estimate), more than --max-memory 0.20 GiB" in lines[0]
    assert not (tmp_path / "workspace.json").exists()
    # The default budget (2 GiB) refuses the finest resolution the option takes.
    fine = run("--resolution", "0.0005", "--output", str(tmp_path), "--no-cache", timeout=60)
    assert fine.returncode == 2 and "more than --max-memory 2.00 GiB" in fine.stderr
    bad = run("--max-memory", "lots", "--output", str(tmp_path), timeout=30)
    assert bad.returncode == 2 and "not a size" in bad.stderr


def test_memory_estimate_covers_the_measured_peaks():
    # Resident peaks measured with figures on (docs/workspace.md, Memory): S strokes+passive,
    # method 1 at 2, 1.5 and 1 mm, method 2 at 2 mm; the lattice nodes of lattice_nodes().
    from hybrid_kinematics.workspace_cli import estimate_memory

    measured = [
        (8_276_760, ["sampling"], 267e6),
        (19_077_394, ["sampling"], 321e6),
        (63_115_595, ["sampling"], 822e6),
        (8_276_760, ["grid"], 271e6),
        (19_077_394, ["grid"], 371e6),
    ]
    for nodes, methods, peak in measured:
        assert peak < estimate_memory(nodes, methods) < 1.6 * peak + 100e6
