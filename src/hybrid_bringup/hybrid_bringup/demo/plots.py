"""The demo's plots (matplotlib, Agg backend: no display needed), like the paper's Fig. 10.

* :func:`plot_serial_joints` (Fig. 10a): theta1..theta4 (``wrist_1``, ``wrist_2``,
  ``wrist_3``, ``tool_roll``) against the tool's y along the line move;
* :func:`plot_leg_strokes` (Fig. 10b): the leg strokes q_A, q_B, q_C against the tool's y;
* :func:`plot_velocities` and :func:`plot_accelerations`: every joint's velocity and
  acceleration against time over the move, with the description's limits.

"Commanded" is what the drives were sent: the PVT knots (markers) and, for velocities and
accelerations, the cubic Hermite the drives interpolate between them
(:meth:`.pvt.JointKnots.sample`). "Simulated actual" is the drives' position actual value of
every SYNC; its velocity is a difference quotient over :data:`DIFFERENCE_SPAN` samples on
each side, against the frames' log times. The accelerations are the commanded ones only: a
second difference of whole counts at log times that jitter by milliseconds (the simulated
drives share one thread with the driver's process) is noise, not the drives' acceleration.
The velocity and acceleration axes show the limits (dashed) with a margin.

Time runs from the IPM start (the SYNC after the drives' start controlword) on the host's
clock, the log's. The commanded curve is on the drives' interpolation clock from there. The
simulated drives step from one thread of the driver's process: on a loaded machine their
clock loses time against the host's, and their actual curve then lags and stretches.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, List, Tuple, Union

import numpy as np

from .analysis import LogAnalysis, MoveAnalysis

__all__ = [
    "DIFFERENCE_SPAN",
    "pyplot",
    "plot_serial_joints",
    "plot_leg_strokes",
    "plot_velocities",
    "plot_accelerations",
    "differentiate",
]

#: Samples on each side of the difference quotients of the simulated actual positions.
DIFFERENCE_SPAN = 5
_DPI = 110
_COMMANDED, _ACTUAL, _LIMIT = "tab:blue", "tab:orange", "tab:red"
_SERIAL_LABELS = (r"$\theta_1$", r"$\theta_2$", r"$\theta_3$", r"$\theta_4$")
_LEG_LABELS = ("$q_A$", "$q_B$", "$q_C$")


def pyplot() -> Any:
    """The pyplot module of matplotlib, on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def differentiate(t: np.ndarray, x: np.ndarray, span: int = DIFFERENCE_SPAN) -> np.ndarray:
    """Central difference quotient of (N, ...) ``x`` at ``t`` over ``span`` samples a side.

    The ends use the samples there are (one-sided); fewer than 2 samples give zeros.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n = t.size
    if n < 2:
        return np.zeros_like(x)
    i = np.arange(n)
    lo, hi = np.clip(i - span, 0, n - 1), np.clip(i + span, 0, n - 1)
    dt = t[hi] - t[lo]
    dt[dt <= 0.0] = np.nan
    shape = (-1,) + (1,) * (x.ndim - 1)
    out = (x[hi] - x[lo]) / dt.reshape(shape)
    return np.nan_to_num(out, nan=0.0)


def _save(fig: Any, path: Path, **adjust: float) -> Path:
    plt = pyplot()
    # fixed margins: tight_layout measures every text, seconds on a loaded machine
    fig.subplots_adjust(**{"left": 0.1, "right": 0.97, "bottom": 0.08, "top": 0.92, **adjust})
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def _title(move: MoveAnalysis, what: str) -> str:
    return f"{what} - move {move.name!r} ({move.outcome.sent_at:.3f} s wall-clock start)"


def _joints_against_y(
    move: MoveAnalysis,
    columns: Tuple[int, ...],
    labels: Tuple[str, ...],
    scale: float,
    unit: str,
    path: Path,
    title: str,
) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(len(columns), 1, figsize=(7.5, 2.1 * len(columns) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    y_cmd = move.commanded_tool[:, 1, 3] * 1e3
    y_act = move.actual_tool[:, 1, 3] * 1e3
    for ax, col, label in zip(axes, columns, labels):
        ax.plot(
            y_cmd,
            move.commanded_joints[:, col] * scale,
            "o",
            ms=2.5,
            color=_COMMANDED,
            label="commanded (PVT knots)",
        )
        ax.plot(
            y_act,
            move.actual.positions[:, col] * scale,
            "-",
            lw=1.2,
            color=_ACTUAL,
            label="simulated actual (TPDO)",
        )
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("tool0 y [mm] (base frame)")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path, hspace=0.12, left=0.13)


def plot_serial_joints(move: MoveAnalysis, path: Union[str, Path]) -> Path:
    """Fig. 10a: the serial joints theta1..theta4 (rad) against the tool's y (mm)."""
    return _joints_against_y(
        move,
        (3, 4, 5, 6),
        _SERIAL_LABELS,
        1.0,
        "rad",
        Path(path),
        _title(move, "Serial joints against the tool's y (Fig. 10a)"),
    )


def plot_leg_strokes(move: MoveAnalysis, path: Union[str, Path]) -> Path:
    """Fig. 10b: the leg strokes q_A, q_B, q_C (mm) against the tool's y (mm)."""
    return _joints_against_y(
        move,
        (0, 1, 2),
        _LEG_LABELS,
        1e3,
        "mm",
        Path(path),
        _title(move, "Leg strokes against the tool's y (Fig. 10b)"),
    )


def _commanded_curves(
    analysis: LogAnalysis, move: MoveAnalysis
) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(t, qd, qdd) of each PVT sequence of the move, t from the move's first knot."""
    out, offset = [], 0.0
    for knots in move.knots:
        t, _, qd, qdd = knots.sample(analysis.joint_map)
        out.append((t + offset, qd, qdd))
        offset += float(knots.times[-1])
    return out


def _actual_start(move: MoveAnalysis) -> float:
    """Wall-clock time of the move's first knot: the SYNC of its IPM start, else its frame."""
    if np.isfinite(move.motion_started_at):
        return move.motion_started_at
    if move.knots:
        return float(move.knots[0].sent_at[0])
    return move.outcome.sent_at


def _per_joint(
    analysis: LogAnalysis,
    move: MoveAnalysis,
    which: int,
    limits: Tuple[float, ...],
    path: Path,
    title: str,
) -> Path:
    plt = pyplot()
    names = analysis.joint_map.joint_names
    units = [s.joint_unit for s in analysis.joint_map.scalings]
    suffix = "/s" if which == 1 else "/s²"
    fig, axes = plt.subplots(4, 2, figsize=(10, 10), sharex=True)
    flat = axes.ravel()
    curves = _commanded_curves(analysis, move)
    t_act = move.actual.times - _actual_start(move)
    v_act = differentiate(move.actual.times, move.actual.positions)
    for j, (ax, name) in enumerate(zip(flat, names)):
        peak = 0.0
        for n, (t, qd, qdd) in enumerate(curves):
            values = (qd if which == 1 else qdd)[:, j]
            peak = max(peak, float(np.max(np.abs(values), initial=0.0)))
            ax.plot(
                t,
                values,
                color=_COMMANDED,
                lw=1.2,
                label="commanded (drives' Hermite)" if n == 0 else None,
            )
        if which == 1:
            ax.plot(
                t_act,
                v_act[:, j],
                color=_ACTUAL,
                lw=0.9,
                alpha=0.8,
                label="simulated actual (difference quotient)",
            )
        for sign in (1.0, -1.0):
            ax.axhline(
                sign * limits[j],
                color=_LIMIT,
                ls="--",
                lw=1.0,
                label="limit (description)" if sign > 0 else None,
            )
        span = 1.25 * max(limits[j], peak)
        ax.set_ylim(-span, span)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel(f"[{units[j]}{suffix}]")
        ax.grid(True, alpha=0.3)
    flat[0].legend(loc="best", fontsize=7)
    flat[-1].axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("time from the IPM start [s] (host clock)")
    axes[-2, 1].xaxis.set_tick_params(labelbottom=True)
    axes[-2, 1].set_xlabel("time from the first PVT knot [s]")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path, hspace=0.3, wspace=0.25, bottom=0.06, top=0.93)


def plot_velocities(analysis: LogAnalysis, move: MoveAnalysis, path: Union[str, Path]) -> Path:
    """Every joint's velocity over the move against its limit (description ``limits.velocity``)."""
    limits = tuple(analysis.joint_map_limits("velocity"))
    return _per_joint(
        analysis, move, 1, limits, Path(path), _title(move, "Joint velocities and their limits")
    )


def plot_accelerations(analysis: LogAnalysis, move: MoveAnalysis, path: Union[str, Path]) -> Path:
    """Every joint's acceleration over the move against its limit (``limits.acceleration``)."""
    limits = tuple(analysis.joint_map_limits("acceleration"))
    return _per_joint(
        analysis,
        move,
        2,
        limits,
        Path(path),
        _title(move, "Joint accelerations and their limits"),
    )
