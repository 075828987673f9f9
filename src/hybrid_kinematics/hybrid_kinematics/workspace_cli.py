r"""``hybrid_workspace``: compute a reachable workspace, write its figures, mesh and JSON.

    hybrid_workspace --point S --constraints strokes+passive --method both \\
        --resolution 0.002 --output ws/

writes into the output directory

* ``workspace.json``: point, constraints, method, resolution_m, volume_l (and its error
  estimate, the boundary mesh's volume), extents_m {x, y, z: [min, max]}, alpha_range,
  beta_range, h_range (rad and m), samples, seconds, the robot hash and cache key, the files,
  and with ``--method both`` each method's figures and their ``agreement`` (volume difference
  in percent, Hausdorff distance between the boundaries);
* ``boundary.ply`` (or ``.stl``; with both methods ``boundary_sampling.*`` and
  ``boundary_grid.*``): the boundary surface, readable by trimesh and MeshLab;
* ``workspace_3d.png``, ``workspace_slices.png`` (sections like Fig. 6b / Fig. 8, each
  boundary stretch labelled by its limit) and ``workspace_parameters.png`` (Fig. 6a).

Results are cached by a hash of the robot parameters and the options (``--cache-dir``,
default ``$XDG_CACHE_HOME/hybrid_workspace`` or ``~/.cache/hybrid_workspace``;
``--no-cache`` to recompute). Exit codes: 0 done, 1 the workspace could not be computed
(empty set, bad description), 2 bad options (argparse).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

from .errors import KinematicsError
from .robot import HybridRobot, load_robot
from .rotations import zyz_to_matrix
from .workspace import (
    DEFAULT_POINT,
    DEFAULT_RESOLUTION,
    POINTS,
    EmptyWorkspaceError,
    ProgressFn,
    WorkspaceResult,
    WorkspaceSpec,
    compare,
    grid_workspace,
    lattice_nodes,
    sample_workspace,
)
from .workspace_limits import CONSTRAINT_SETS, DEFAULT_CONSTRAINTS
from .workspace_mesh import Mesh, VoxelGrid, write_mesh

__all__ = [
    "main",
    "robot_hash",
    "cache_key",
    "save_result",
    "load_result",
    "estimate_memory",
    "CACHE_VERSION",
]

#: Bump when a change of the code changes cached results.
CACHE_VERSION = 2
#: Default --max-memory, bytes.
DEFAULT_MAX_MEMORY = 2 * 1024**3
#: The memory model of :func:`estimate_memory` (bytes; fitted with margin to resident peaks
#: measured with figures on, docs/workspace.md "Memory"): the interpreter, libraries,
#: working chunks and figures ...
MEMORY_BASE = 250 * 1024**2
#: ... plus this much per node of the lattice over the set, per method.
MEMORY_PER_NODE = {"sampling": 12.0, "grid": 12.0}
METHODS = ("sampling", "grid", "both")


def robot_hash(robot: HybridRobot) -> str:
    """SHA-256 (hex, 16 digits) of every robot parameter the workspace depends on."""
    d = robot.description
    payload = {
        "geometry": dataclasses.asdict(d.geometry),
        "working_mode": list(d.working_mode),
        "lower": list(d.limits.lower),
        "upper": list(d.limits.upper),
        # the effective limits (the +counts sets)
        "effective_lower": [lim.lower for lim in d.joint_limits],
        "effective_upper": [lim.upper for lim in d.joint_limits],
        "passive": dataclasses.asdict(d.passive_limits),
        "home": dataclasses.asdict(d.home),
        "characteristic_length": d.characteristic_length,
    }
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_key(robot: HybridRobot, spec: WorkspaceSpec, method: str, resolution: float) -> str:
    """SHA-256 (hex, 24 digits) of the robot parameters and the options of one result."""
    payload = {
        "version": CACHE_VERSION,
        "robot": robot_hash(robot),
        "spec": spec.key(),
        "method": method,
        "resolution": repr(float(resolution)),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:24]


def save_result(path: Path, result: WorkspaceResult) -> None:
    """Store a result as one ``.npz`` (arrays) with its summary inside (JSON)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    meta = {
        "summary": result.summary(),
        "spec": {
            "point": result.spec.point,
            "constraints": result.spec.constraints,
            "tool_rotation": result.spec.tool_rotation,
            "tool_roll": result.spec.tool_roll,
        },
        "grid": {"step": result.grid.step, "level": result.grid.level, "kind": result.grid.kind},
    }
    np.savez_compressed(
        tmp,
        meta=np.array(json.dumps(meta)),
        origin=np.asarray(result.grid.origin),
        values=result.grid.values,
        vertices=result.mesh.vertices,
        faces=result.mesh.faces,
        platform_samples=result.platform_samples,
        extents=result.extents_m,
    )
    os.replace(tmp, path)


def load_result(path: Path) -> WorkspaceResult:
    """A result stored by :func:`save_result`.

    Raises:
        OSError, ValueError, KeyError: not a readable result file.
    """
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        s, spec_d, g = meta["summary"], meta["spec"], meta["grid"]
        rot = spec_d["tool_rotation"]
        spec = WorkspaceSpec(
            spec_d["point"],
            spec_d["constraints"],
            None if rot is None else tuple((float(r[0]), float(r[1]), float(r[2])) for r in rot),
            float(spec_d["tool_roll"]),
        )
        steps = s["parameter_steps"]
        return WorkspaceResult(
            spec=spec,
            method=s["method"],
            resolution_m=float(s["resolution_m"]),
            volume_l=float(s["volume_l"]),
            volume_coarse_l=float(s["volume_coarse_l"]),
            mesh_volume_l=float(s["mesh_volume_l"]),
            extents_m=np.array(z["extents"]),
            alpha_range=(float(s["alpha_range"][0]), float(s["alpha_range"][1])),
            beta_range=(float(s["beta_range"][0]), float(s["beta_range"][1])),
            h_range=(float(s["h_range"][0]), float(s["h_range"][1])),
            parameter_steps=None if steps is None else (steps[0], steps[1], steps[2]),
            samples=int(s["samples"]),
            inside=int(s["inside"]),
            seconds=float(s["seconds"]),
            grid=VoxelGrid(
                np.array(z["origin"]),
                float(g["step"]),
                z["values"],  # a fresh array already: no second copy of the lattice
                g["level"],
                g["kind"],
            ),
            mesh=Mesh(np.array(z["vertices"]), np.array(z["faces"])),
            platform_samples=np.array(z["platform_samples"]),
            notes=list(s["notes"]),
        )


def _default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hybrid_workspace"


def _resolution(text: str) -> float:
    """The --resolution argument: metres within [0.0005, 0.05]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and 0.0005 <= value <= 0.05):
        raise argparse.ArgumentTypeError(
            f"{text} m is outside [0.0005, 0.05] m (0.5 mm to 5 cm; the default is "
            f"{DEFAULT_RESOLUTION} m)"
        )
    return value


_UNITS = {"": 1, "K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}


def _memory(text: str) -> int:
    """The --max-memory argument: bytes, with an optional K, M, G or T (binary: KiB ...)."""
    t = text.strip().upper().removesuffix("B").removesuffix("I")
    unit = t[-1] if t and t[-1] in "KMGT" else ""
    try:
        value = float(t[: len(t) - len(unit)]) * _UNITS[unit]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a size: {text!r} (e.g. 2G, 1500M, 3.5GiB or bytes)"
        ) from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive size, got {text}")
    return int(value)


def _gib(n_bytes: float) -> str:
    return f"{n_bytes / 1024**3:.2f} GiB"


def estimate_memory(nodes: int, methods: List[str]) -> int:
    """Estimated resident peak of a run, bytes: MEMORY_BASE + MEMORY_PER_NODE per method.

    Args:
        nodes: :func:`~hybrid_kinematics.workspace.lattice_nodes` at the run's resolution.
        methods: the methods of the run (their results are all kept until the end).
    """
    return int(MEMORY_BASE + nodes * sum(MEMORY_PER_NODE[m] for m in methods))


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hybrid_workspace",
        description=(
            "Reachable workspace of the hybrid robot's platform origin P, wrist centre S or "
            "tool0: volume, extents, univocal parameter ranges (alpha, beta, h), boundary mesh, "
            "figures and workspace.json."
        ),
    )
    p.add_argument("--point", choices=POINTS, default=DEFAULT_POINT, help="default: %(default)s")
    p.add_argument(
        "--constraints",
        choices=CONSTRAINT_SETS,
        default=DEFAULT_CONSTRAINTS,
        metavar="NAME",
        help=(
            f"one of {', '.join(CONSTRAINT_SETS)}; the sets without +counts are the paper's "
            "mechanism (joint limits of robot.yaml), +counts cuts the legs and the wrist to "
            "the drives' count limits, the robot as commissioned (default: %(default)s)"
        ),
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="sampling",
        help="sampling: (alpha, beta, h) through the closed-form maps; grid: inverse "
        "kinematics at every node of a Cartesian lattice; both: and their agreement "
        "(default: %(default)s)",
    )
    p.add_argument(
        "--resolution",
        type=_resolution,
        default=DEFAULT_RESOLUTION,
        metavar="METRES",
        help="lattice step of the voxels (default: %(default)s m)",
    )
    p.add_argument(
        "--output",
        type=Path,
        default=Path("workspace"),
        metavar="DIR",
        help="output directory (default: ./workspace)",
    )
    p.add_argument(
        "--tool-zyz",
        type=_finite,
        nargs=3,
        metavar=("PHI", "THETA", "PSI"),
        help="tool0 orientation as ZYZ angles in rad, R = Rz(phi) Ry(theta) Rz(psi) "
        "(default: the home pose's)",
    )
    p.add_argument(
        "--tool-roll",
        type=_finite,
        default=0.0,
        metavar="RAD",
        help="tool_roll for --point tool0 (default: 0)",
    )
    p.add_argument("--mesh-format", choices=("ply", "stl"), default="ply")
    p.add_argument("--description", help="robot.yaml to use (default: hybrid_description's)")
    p.add_argument(
        "--cache-dir",
        type=Path,
        default=None,
        help="cache directory (default: $XDG_CACHE_HOME/hybrid_workspace)",
    )
    p.add_argument("--no-cache", action="store_true", help="recompute, and store nothing")
    p.add_argument(
        "--max-memory",
        type=_memory,
        default=DEFAULT_MAX_MEMORY,
        metavar="SIZE",
        help="refuse a run whose estimated memory exceeds this, e.g. 4G or 1500M "
        "(default: 2G); the estimate grows as (1 / resolution)^3",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--progress",
        choices=("auto", "on", "off"),
        default="auto",
        help="progress bar on stderr (auto: when stderr is a terminal)",
    )
    return p


def _progress_bar(label: str, mode: str) -> Tuple[ProgressFn, Callable[[], None]]:
    """A tqdm bar driven by (done, total) calls, and its closer."""
    from tqdm import tqdm

    disable = {"auto": None, "on": False, "off": True}[mode]
    bar = tqdm(total=None, desc=label, unit="slice", disable=disable, file=sys.stderr, leave=False)

    def update(done: int, total: int) -> None:
        if bar.total != total:
            bar.total = total
        bar.n = done
        bar.refresh()

    return update, bar.close


def _compute(
    robot: HybridRobot,
    spec: WorkspaceSpec,
    method: str,
    resolution: float,
    cache_dir: Optional[Path],
    progress: str,
) -> Tuple[WorkspaceResult, bool, str]:
    """One method's result, from the cache if there; (result, cache hit, key)."""
    key = cache_key(robot, spec, method, resolution)
    path = cache_dir / f"{key}.npz" if cache_dir is not None else None
    if path is not None and path.exists():
        try:
            return load_result(path), True, key
        except (OSError, ValueError, KeyError):
            pass  # a damaged entry: compute again and overwrite it
    update, close = _progress_bar(f"{method} {spec.point} {spec.constraints}", progress)
    try:
        fn = sample_workspace if method == "sampling" else grid_workspace
        result = fn(robot, spec, resolution, progress=update)
    finally:
        close()
    if path is not None:
        save_result(path, result)
    return result, False, key


def _writable_dir(option: str, path: Path) -> Optional[str]:
    """None when ``path`` is (or was made) a writable directory, else the error message."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        return f"{option} {path}: exists and is not a directory"
    except OSError as exc:
        return f"{option} {path}: cannot create the directory ({exc.strerror or exc})"
    if not os.access(path, os.W_OK | os.X_OK):
        return f"{option} {path}: the directory is not writable"
    return None


def main(argv: Optional[List[str]] = None) -> int:
    """The ``hybrid_workspace`` executable.

    Args:
        argv: command line arguments (default ``sys.argv[1:]``).

    Returns:
        0 on success, 1 when the workspace cannot be computed; bad options exit with 2.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if args.point != "tool0" and (args.tool_zyz is not None or args.tool_roll != 0.0):
        parser.error("--tool-zyz and --tool-roll apply to --point tool0 only")
    t0 = time.perf_counter()
    out_dir: Path = args.output
    cache_dir = None if args.no_cache else (args.cache_dir or _default_cache_dir())
    bad = _writable_dir("--output", out_dir)
    if bad is None and cache_dir is not None:
        bad = _writable_dir("--cache-dir", cache_dir)
    if bad is not None:
        print(f"hybrid_workspace: error: {bad}", file=sys.stderr)
        return 2
    try:
        robot = load_robot(args.description)
        rotation = None
        if args.tool_zyz is not None:
            R = zyz_to_matrix(*args.tool_zyz)
            rotation = tuple((float(r[0]), float(r[1]), float(r[2])) for r in R)
        spec = WorkspaceSpec(args.point, args.constraints, rotation, args.tool_roll)
        methods = ["sampling", "grid"] if args.method == "both" else [args.method]
        cached_all = cache_dir is not None and all(
            (cache_dir / f"{cache_key(robot, spec, m, args.resolution)}.npz").exists()
            for m in methods
        )
        if not cached_all:
            need = estimate_memory(lattice_nodes(robot, spec, args.resolution), methods)
            if need > args.max_memory:
                print(
                    f"hybrid_workspace: error: --resolution {args.resolution:g} m needs about "
                    f"{_gib(need)} (estimate), more than --max-memory {_gib(args.max_memory)}: "
                    "use a coarser --resolution or a larger --max-memory",
                    file=sys.stderr,
                )
                return 2
        results: Dict[str, WorkspaceResult] = {}
        hits: Dict[str, bool] = {}
        keys: Dict[str, str] = {}
        for m in methods:
            results[m], hits[m], keys[m] = _compute(
                robot, spec, m, args.resolution, cache_dir, args.progress
            )
        files: Dict[str, Any] = {}
        for m, res in results.items():
            name = "boundary" if len(results) == 1 else f"boundary_{m}"
            files[f"mesh_{m}"] = write_mesh(out_dir / f"{name}.{args.mesh_format}", res.mesh).name
        primary = results[methods[0]]
        if not args.no_figures:
            from .workspace_figures import plot_3d, plot_parameters, plot_slices

            files["figure_3d"] = plot_3d(primary, out_dir / "workspace_3d.png").name
            files["figure_slices"] = plot_slices(
                robot, primary, out_dir / "workspace_slices.png"
            ).name
            files["figure_parameters"] = plot_parameters(
                primary, out_dir / "workspace_parameters.png"
            ).name
        summary = primary.summary()
        summary["method"] = args.method
        summary["seconds"] = sum(r.seconds for r in results.values())
        summary["wall_seconds"] = time.perf_counter() - t0
        summary["robot"] = {
            "name": robot.description.robot_name,
            "source": robot.description.source,
            "hash": robot_hash(robot),
        }
        summary["cache"] = {
            "dir": None if cache_dir is None else str(cache_dir),
            "keys": keys,
            "hits": hits,
        }
        summary["files"] = files
        summary["volume_method"] = (
            "method 1 (sampling): change of variables, |det d(x,y,z)/d(alpha,beta,h)| "
            "integrated exactly over the inside h of each (alpha, beta) column, the columns "
            "summed by the midpoint rule with 8 x 8 sub-columns on the boundary of the set's "
            "(alpha, beta) projection; method 2 (grid): inside nodes x step^3. "
            "volume_error_l = |volume_l - volume_coarse_l|, volume_coarse_l the same estimator "
            "at twice the step (method 1: columns twice as wide in alpha and in beta; method 2: "
            "every other node): an estimate of the error, not a bound (docs/workspace.md, "
            "Convergence)"
        )
        if len(results) == 2:
            summary["methods"] = {m: r.summary() for m, r in results.items()}
            summary["agreement"] = compare(results["sampling"], results["grid"]).summary()
        (out_dir / "workspace.json").write_text(json.dumps(summary, indent=2) + "\n")
    except (KinematicsError, EmptyWorkspaceError, ValueError, OSError) as exc:
        print(f"hybrid_workspace: error: {exc}", file=sys.stderr)
        return 1
    line = (
        f"{spec.point} {spec.constraints} ({args.method}, {args.resolution:g} m): "
        f"{primary.volume_l:.4f} l +- {primary.volume_error_l:.4f} l"
    )
    if "agreement" in summary:
        a = summary["agreement"]
        line += (
            f"; grid {results['grid'].volume_l:.4f} l, difference "
            f"{a['volume_difference_percent']:+.3f} %, Hausdorff {1e3 * a['hausdorff_m']:.2f} mm"
        )
    cached = [m for m, hit in hits.items() if hit]
    if cached:
        line += f" (cached: {', '.join(cached)})"
    print(line)
    print(f"written: {out_dir / 'workspace.json'} and {', '.join(str(v) for v in files.values())}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
