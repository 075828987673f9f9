"""Snapshots of the robot along the line, like the paper's Fig. 7, drawn from the kinematics.

Each snapshot is one joint vector (a commanded PVT knot of the line move) drawn as a 3-D line
drawing in base_link, every point computed by :mod:`hybrid_kinematics` for that vector:

* the base: the joint points P1^A, P1^C (on the j_b axis) and P1^B
  (:meth:`~hybrid_kinematics.ExechonModule.base_points`), joined as a triangle;
* the legs A, B, C: from their base joint point to their platform joint point P4^A, P5^B,
  P4^C (:meth:`~hybrid_kinematics.ExechonModule.platform_points` of the platform pose the
  forward kinematics gives, :meth:`~hybrid_kinematics.HybridRobot.forward_platform`);
* the moving platform: the triangle P4^A, P5^B, P4^C and its centre P;
* the wrist: P -> wrist centre S -> P4^D (the point ``(0, 0, e_z^D)`` of tool0, on the tool
  axis) -> tool0 E (frames of :meth:`~hybrid_kinematics.HybridRobot.frames`);
* the tool: its axes at E (x red, y green, z blue), and the commanded line's path.

So a wrong forward kinematics or a wrong joint decoding shows as a robot that does not reach
the path; nothing of it is a stored picture.

The snapshots stand at even steps along the line (-100, -50, 0, +50, +100 mm for the paper's
line), as in the paper's Fig. 7, not at even steps of time (the cubic time law spends more
time near the ends): :func:`line_snapshots` interpolates the commanded knots' joints at those
fractions of the line (the knots are 20 ms apart; linear interpolation of the joints there
moves the tool by well under a micrometre).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Sequence, Union

import numpy as np

from hybrid_kinematics import HybridRobot

from .plots import pyplot

__all__ = ["robot_points", "snapshot_indices", "line_snapshots", "plot_snapshots"]

_TOOL_AXIS_LENGTH = 0.04


def robot_points(robot: HybridRobot, joints: Sequence[float]) -> Dict[str, np.ndarray]:
    """The drawn points of the robot at ``joints`` (each a (3,) array in base_link, m).

    Keys: ``P1A``, ``P1B``, ``P1C`` (base joints), ``P4A``, ``P5B``, ``P4C`` (platform
    joints), ``P`` (platform origin), ``S`` (wrist centre), ``P4D`` (on the tool axis),
    ``E`` (tool0), and ``R_E``, the (3, 3) tool orientation.

    Raises:
        hybrid_kinematics.KinematicsError: joints without a platform pose.
    """
    q = np.asarray(joints, dtype=float)
    platform = robot.forward_platform(q[:3])
    base = robot.exechon.base_points()
    top = robot.exechon.platform_points(*platform)
    frames = robot.frames(q, platform=platform)
    E = frames["tool0"]
    p4d = E @ np.array([0.0, 0.0, robot.geometry.e_z_d, 1.0])
    return {
        "P1A": np.array(base[0]),
        "P1B": np.array(base[1]),
        "P1C": np.array(base[2]),
        "P4A": np.array(top[0]),
        "P5B": np.array(top[1]),
        "P4C": np.array(top[2]),
        "P": frames["platform"][:3, 3].copy(),
        "S": frames["wrist_center"][:3, 3].copy(),
        "P4D": p4d[:3],
        "E": E[:3, 3].copy(),
        "R_E": E[:3, :3].copy(),
    }


def snapshot_indices(count: int, snapshots: int) -> np.ndarray:
    """``snapshots`` indices spread evenly over ``count`` samples (first and last included)."""
    if count <= 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.linspace(0, count - 1, max(1, min(snapshots, count))).round().astype(int))


def line_snapshots(
    joints: np.ndarray, tool_positions: np.ndarray, line: Any, snapshots: int
) -> np.ndarray:
    """(snapshots, 7) joints at even fractions 0, 1/(n-1), ..., 1 of the line ``a`` -> ``b``.

    Args:
        joints: (N, 7) the commanded knots along the move.
        tool_positions: (N, 3) their tool0 positions (forward kinematics).
        line: (2, 3) the line's start and end.
        snapshots: how many, >= 1 (1: the line's middle).

    The knots' fraction along the line (the projection, clipped to [0, 1]) must rise along
    the move (a straight MoveLinear); the knots where it stands still (the hold before the
    motion) are passed over.
    """
    q = np.asarray(joints, dtype=float).reshape(-1, 7)
    p = np.asarray(tool_positions, dtype=float).reshape(-1, 3)
    a, b = (np.asarray(v, dtype=float) for v in np.asarray(line, dtype=float).reshape(2, 3))
    d = b - a
    u = np.clip((p - a) @ d / float(d @ d), 0.0, 1.0)
    rising = np.concatenate(([True], np.diff(u) > 0.0))
    u, q = u[rising], q[rising]
    targets = np.linspace(0.0, 1.0, snapshots) if snapshots > 1 else np.array([0.5])
    return np.column_stack([np.interp(targets, u, q[:, j]) for j in range(q.shape[1])])


def _line(ax: Any, a: np.ndarray, b: np.ndarray, **kw: Any) -> None:
    ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], **kw)


def plot_snapshots(
    robot: HybridRobot,
    joints: np.ndarray,
    path: Union[str, Path],
    *,
    snapshots: int = 5,
    line: Any = None,
    tool_positions: Any = None,
    title: str = "The robot at even steps along the line (Fig. 7), drawn from the kinematics",
) -> Path:
    """Draw ``snapshots`` robots of (N, 7) ``joints`` into one 3-D figure (PNG).

    Args:
        robot: the kinematics.
        joints: the joint vectors along the move (e.g. the commanded knots).
        path: the PNG to write.
        snapshots: how many robots to draw (first and last included).
        line: optional (2, 3) start and end of the commanded line, drawn dashed.
        tool_positions: (N, 3) tool0 of ``joints``; with ``line``, the robots stand at even
            steps along the line (:func:`line_snapshots`), else at evenly spread knots.
        title: the figure's title.

    Returns:
        ``path``.
    """
    plt = pyplot()
    q = np.asarray(joints, dtype=float).reshape(-1, 7)
    if line is not None and tool_positions is not None:
        q = line_snapshots(q, tool_positions, line, snapshots)
    idx = snapshot_indices(q.shape[0], snapshots)
    fig = plt.figure(figsize=(11, 5.2))
    views = ((22.0, -60.0, "perspective"), (0.0, -90.0, "front (x-z plane, seen from -y)"))
    cmap = plt.get_cmap("viridis")
    everything: List[np.ndarray] = []
    for v, (elev, azim, view_name) in enumerate(views):
        ax = fig.add_subplot(1, 2, v + 1, projection="3d")
        for n, i in enumerate(idx):
            pts = robot_points(robot, q[i])
            color = cmap(n / max(1, len(idx) - 1))
            kw = {"color": color, "lw": 1.4}
            y_mm = round(1e3 * float(pts["E"][1]))
            label = (f"y = {y_mm:+d} mm" if y_mm else "y = 0 mm") if v == 0 else None
            _line(ax, pts["P1A"], pts["P1C"], color="0.35", lw=2.0)
            _line(ax, pts["P1A"], pts["P1B"], color="0.35", lw=1.0)
            _line(ax, pts["P1C"], pts["P1B"], color="0.35", lw=1.0)
            _line(ax, pts["P1A"], pts["P4A"], label=label, **kw)
            _line(ax, pts["P1B"], pts["P5B"], **kw)
            _line(ax, pts["P1C"], pts["P4C"], **kw)
            for a, b in (("P4A", "P5B"), ("P5B", "P4C"), ("P4C", "P4A")):
                _line(ax, pts[a], pts[b], color=color, lw=2.2)
            _line(ax, pts["P"], pts["S"], color=color, lw=1.0, ls=":")
            _line(ax, pts["S"], pts["P4D"], color=color, lw=2.0)
            _line(ax, pts["P4D"], pts["E"], color=color, lw=2.0)
            for axis, c in zip(range(3), ("r", "g", "b")):
                tip = pts["E"] + _TOOL_AXIS_LENGTH * pts["R_E"][:, axis]
                _line(ax, pts["E"], tip, color=c, lw=0.9)
            ax.scatter(*np.array([pts["S"], pts["E"]]).T, color=color, s=8)
            everything.extend(
                pts[k] for k in ("P1A", "P1B", "P1C", "P4A", "P5B", "P4C", "S", "P4D", "E")
            )
        if line is not None:
            ln = np.asarray(line, dtype=float).reshape(2, 3)
            _line(
                ax,
                ln[0],
                ln[1],
                color="k",
                ls="--",
                lw=1.0,
                label="commanded line" if v == 0 else None,
            )
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(view_name, fontsize=9)
        if v == 1:  # seen along y: its ticks would pile up
            ax.set_yticks([])
            ax.set_ylabel("")
        if v == 0:
            ax.legend(loc="upper left", fontsize=7)
    pts_all = np.array(everything) if everything else np.zeros((1, 3))
    centre = (pts_all.max(axis=0) + pts_all.min(axis=0)) / 2.0
    half = float(np.max(pts_all.max(axis=0) - pts_all.min(axis=0))) / 2.0 + 0.02
    for ax in fig.axes:
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1.0, 1.0, 1.0))
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.03, top=0.9, wspace=0.05)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
