"""The demo's plots (matplotlib, Agg backend: no display needed), like the paper's Fig. 10.

* :func:`plot_serial_joints` (Fig. 10a): theta1..theta4 (``wrist_1``, ``wrist_2``,
  ``wrist_3``, ``tool_roll``) against the tool's y along the line move;
* :func:`plot_leg_strokes` (Fig. 10b): the leg strokes q_A, q_B, q_C against the tool's y;
* :func:`plot_line_deviation`: the tool's distance from the line and its rotation from the
  constant orientation, against y: the numbers ``summary.json`` reports, drawn;
* :func:`plot_velocities` and :func:`plot_accelerations`: every joint's velocity and
  acceleration against time over the move, with the description's limits.

"Commanded" is what the drives were sent: the PVT knots (markers) and, for velocities, the
cubic Hermite the drives interpolate between them (:meth:`.pvt.JointKnots.sample`). The
commanded acceleration is each knot segment's mean, its velocity change over its time (held
over the segment: the cubic time law starts and ends with a jump of acceleration). The
drives' Hermite, whose acceleration is linear within each segment and jumps at the knots
(the knots' velocities are whole rpm: 1 rpm of a wrist motor is 1 mrad/s of joint, 0.05
rad/s^2 over a 20 ms segment), is drawn faintly behind it. "Simulated actual" is
the drives' position actual value of every SYNC; its velocity is a difference quotient over
:data:`DIFFERENCE_SPAN` samples on each side, against the frames' log times. No actual
acceleration is drawn: a second difference of whole counts at log times that jitter by
milliseconds is noise, not the drives' acceleration.

Fig. 10a/b draw beside each joint what the paper gives (:mod:`.paper`: its joint range and
home value, a star at the home pose's y) and, in a second column, the actual minus the
commanded joint at the same tool y: the joints' deviation, which the overlaid curves hide.

Time (velocities, accelerations) runs from the IPM start: the SYNC after the drives' start
controlword, which applies the first PVT knot, on the host's clock (the log's). The drives'
interpolation clock starts there too. The simulated drives step from one thread of the
driver's process: on a loaded machine their clock loses time against the host's, and their
actual curve then lags and stretches.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, List, Sequence, Tuple, Union

import numpy as np

from . import paper
from .analysis import LogAnalysis, MoveAnalysis

__all__ = [
    "DIFFERENCE_SPAN",
    "TIME_LABEL",
    "pyplot",
    "plot_serial_joints",
    "plot_leg_strokes",
    "plot_line_deviation",
    "plot_velocities",
    "plot_accelerations",
    "differentiate",
    "knot_accelerations",
    "same_y_deviation",
]

#: Samples on each side of the difference quotients of the simulated actual positions.
DIFFERENCE_SPAN = 5
#: The time axis of every plot against time.
TIME_LABEL = "time from the IPM start (the first PVT knot) [s]"
_DPI = 110
_COMMANDED, _ACTUAL, _LIMIT, _PAPER = "tab:blue", "tab:orange", "tab:red", "black"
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


def knot_accelerations(times: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """(K - 1, J) each knot segment's mean acceleration: its velocity change over its time.

    What the drives' cubic between two knots gives on average over the segment (its
    acceleration is linear within it). Fewer than 2 knots give an empty array.
    """
    v = np.asarray(velocities, dtype=float)
    t = np.asarray(times, dtype=float)
    if t.size < 2:
        return np.empty((0,) + v.shape[1:])
    return np.diff(v, axis=0) / np.diff(t).reshape((-1,) + (1,) * (v.ndim - 1))


def same_y_deviation(move: MoveAnalysis) -> Tuple[np.ndarray, np.ndarray]:
    """(y, dq): for every actual sample, its tool y (m) and actual minus commanded joints.

    The commanded joints are interpolated at the sample's tool y along the knots (y rises
    or falls monotonically along a line in j_b), so the difference is the joints' deviation
    at the same place of the path, free of any lag in time. Empty without knots or samples.
    """
    y_cmd = move.commanded_tool[:, 1, 3]
    y_act = move.actual_tool[:, 1, 3]
    q_cmd = move.commanded_joints
    if y_cmd.size < 2 or y_act.size == 0:
        return np.empty(0), np.empty((0, q_cmd.shape[1]))
    order = np.argsort(y_cmd, kind="stable")
    ys, keep = np.unique(y_cmd[order], return_index=True)
    rows = order[keep]
    inside = (y_act >= ys[0]) & (y_act <= ys[-1])
    y = y_act[inside]
    q = np.column_stack([np.interp(y, ys, q_cmd[rows, j]) for j in range(q_cmd.shape[1])])
    return y, move.actual.positions[inside] - q


def _save(fig: Any, path: Path, **adjust: float) -> Path:
    plt = pyplot()
    # fixed margins: tight_layout measures every text, seconds on a loaded machine
    fig.subplots_adjust(**{"left": 0.1, "right": 0.97, "bottom": 0.08, "top": 0.92, **adjust})
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def _title(move: MoveAnalysis, what: str) -> str:
    o = move.outcome
    a = np.asarray(o.start_pose, dtype=float)[:3, 3]
    b = np.asarray(o.goal_pose, dtype=float)[:3, 3]
    planned = f", planned {o.planned_duration:.2f} s" if np.isfinite(o.planned_duration) else ""
    return f"{what}\nmove {move.name!r}: {np.linalg.norm(b - a) * 1e3:.0f} mm{planned}"


def _range_text(name: str, values: np.ndarray, scale: float, unit: str) -> str:
    """The paper's range and home value beside the line's range, in the plot's units."""
    parts = []
    rng = paper.JOINT_RANGES.get(name)
    if rng is not None:
        parts.append(f"paper's range [{rng[0] * scale:.4g}, {rng[1] * scale:.4g}] {unit}")
    else:
        parts.append("range: not in the paper")
    if name in paper.HOME_JOINTS:
        parts.append(f"paper's home {paper.HOME_JOINTS[name] * scale:.4g} {unit}")
    if values.size:
        parts.append(f"this line [{values.min() * scale:.4g}, {values.max() * scale:.4g}] {unit}")
    return "; ".join(parts)


def _joints_against_y(
    analysis: LogAnalysis,
    move: MoveAnalysis,
    columns: Tuple[int, ...],
    labels: Tuple[str, ...],
    scale: float,
    unit: str,
    deviation: Tuple[float, str],
    path: Path,
    title: str,
) -> Path:
    plt = pyplot()
    rows = len(columns)
    fig, axes = plt.subplots(
        rows,
        2,
        figsize=(11.0, 2.3 * rows + 0.9),
        sharex=True,
        gridspec_kw={"width_ratios": (1.6, 1.0)},
    )
    axes = np.atleast_2d(axes)
    names = analysis.joint_map.joint_names
    y_cmd = move.commanded_tool[:, 1, 3] * 1e3
    y_act = move.actual_tool[:, 1, 3] * 1e3
    y_home = analysis.home_tool_y * 1e3
    y_dev, dq = same_y_deviation(move)
    dev_scale, dev_unit = deviation
    for (ax, ax_dev), col, label in zip(axes, columns, labels):
        name = names[col]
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
        if name in paper.HOME_JOINTS:
            ax.plot(
                [y_home],
                [paper.HOME_JOINTS[name] * scale],
                "*",
                ms=11,
                color=_PAPER,
                label="the paper's home pose",
            )
        ax.set_title(
            _range_text(name, move.commanded_joints[:, col], scale, unit), fontsize=8, loc="left"
        )
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(True, alpha=0.3)
        ax_dev.plot(y_dev * 1e3, dq[:, col] * dev_scale, "-", lw=0.9, color=_ACTUAL)
        ax_dev.axhline(0.0, color="0.5", lw=0.8)
        per_count = abs(analysis.joint_map.per_count()[col]) * dev_scale
        ax_dev.set_ylabel(f"[{dev_unit}]")
        ax_dev.set_title(
            f"{label}: actual - commanded at the same y (1 qc = {per_count:.3g} {dev_unit})",
            fontsize=8,
        )
        ax_dev.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="lower right", fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("tool0 y [mm] (base frame)")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path, hspace=0.3, wspace=0.22, left=0.08, bottom=0.07, top=0.9)


def plot_serial_joints(analysis: LogAnalysis, move: MoveAnalysis, path: Union[str, Path]) -> Path:
    """Fig. 10a: the serial joints theta1..theta4 (rad) against the tool's y (mm)."""
    return _joints_against_y(
        analysis,
        move,
        (3, 4, 5, 6),
        _SERIAL_LABELS,
        1.0,
        "rad",
        (1e6, "µrad"),
        Path(path),
        _title(move, "Serial joints against the tool's y (Fig. 10a)"),
    )


def plot_leg_strokes(analysis: LogAnalysis, move: MoveAnalysis, path: Union[str, Path]) -> Path:
    """Fig. 10b: the leg strokes q_A, q_B, q_C (mm) against the tool's y (mm)."""
    return _joints_against_y(
        analysis,
        move,
        (0, 1, 2),
        _LEG_LABELS,
        1e3,
        "mm",
        (1e6, "µm"),
        Path(path),
        _title(move, "Leg strokes against the tool's y (Fig. 10b)"),
    )


def plot_line_deviation(move: MoveAnalysis, path: Union[str, Path]) -> Path:
    """The tool's distance from the line and its rotation from the goal orientation vs y.

    The same arrays as summary.json's ``commanded_max_deviation_m``,
    ``actual_max_deviation_m`` (and median, 99th percentile) and the orientation keys.
    """
    plt = pyplot()
    fig, (ax_p, ax_r) = plt.subplots(2, 1, figsize=(8.5, 6.6), sharex=True)
    y_cmd = move.commanded_tool[:, 1, 3] * 1e3
    y_act = move.actual_tool[:, 1, 3] * 1e3
    cmd, act = move.commanded_deviation * 1e6, move.actual_deviation * 1e6
    if cmd.size:
        ax_p.plot(
            y_cmd,
            cmd,
            "o",
            ms=2.5,
            color=_COMMANDED,
            label=f"commanded (PVT knots): max {cmd.max():.2f} µm",
        )
    if act.size:
        ax_p.plot(
            y_act,
            act,
            "-",
            lw=0.9,
            color=_ACTUAL,
            label=(
                f"simulated actual (per SYNC): max {act.max():.2f} µm, "
                f"median {np.median(act):.2f} µm, 99 % {np.percentile(act, 99):.2f} µm"
            ),
        )
    ax_p.set_ylabel("distance from the line [µm]")
    top = max([float(v.max()) for v in (cmd, act) if v.size] or [1.0])
    ax_p.set_ylim(0.0, 1.35 * top)  # room for the legend above the samples
    ax_p.legend(loc="upper right", fontsize=7)
    ax_p.grid(True, alpha=0.3)
    if move.constant_orientation:
        R = np.asarray(move.outcome.goal_pose, dtype=float)[:3, :3]
        for T, y, color, what in (
            (move.commanded_tool, y_cmd, _COMMANDED, "commanded"),
            (move.actual_tool, y_act, _ACTUAL, "simulated actual"),
        ):
            if T.shape[0]:
                c = (np.einsum("nij,ij->n", T[:, :3, :3], R) - 1.0) / 2.0
                angle = np.arccos(np.clip(c, -1.0, 1.0)) * 1e6
                style = {"ls": "none", "marker": "o", "ms": 2.5} if what == "commanded" else {}
                ax_r.plot(
                    y,
                    angle,
                    color=color,
                    lw=0.9,
                    label=f"{what}: max {angle.max():.1f} µrad",
                    **style,
                )
        ax_r.legend(loc="upper right", fontsize=7)
        ax_r.set_ylim(0.0, 1.35 * ax_r.get_ylim()[1])
    else:
        ax_r.text(0.5, 0.5, "the orientation changes along this move", ha="center")
    ax_r.set_ylabel("rotation from the goal orientation [µrad]")
    ax_r.set_xlabel("tool0 y [mm] (base frame)")
    ax_r.grid(True, alpha=0.3)
    fig.suptitle(_title(move, "Deviation of tool0 from the commanded line"), fontsize=10)
    return _save(fig, Path(path), hspace=0.12, left=0.11, top=0.9)


def _commanded_curves(
    analysis: LogAnalysis, move: MoveAnalysis
) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """(t, qd, qdd, knot t, knot qdd) of each PVT sequence, t from the move's first knot."""
    out, offset = [], 0.0
    for knots in move.knots:
        t, _, qd, qdd = knots.sample(analysis.joint_map)
        acc = knot_accelerations(knots.times, knots.velocities)
        out.append((t + offset, qd, qdd, knots.times + offset, acc))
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
    limits: Sequence[float],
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
        for n, (t, qd, qdd, t_knots, acc_knots) in enumerate(curves):
            first = n == 0
            if which == 1:
                values = qd[:, j]
                ax.plot(
                    t,
                    values,
                    color=_COMMANDED,
                    lw=1.2,
                    label="commanded (drives' Hermite)" if first else None,
                )
            else:
                ax.plot(
                    t,
                    qdd[:, j],
                    color=_COMMANDED,
                    lw=0.6,
                    alpha=0.25,
                    label="within segments (drives' Hermite, whole-rpm knots)" if first else None,
                )
                values = acc_knots[:, j]
                if values.size:  # each segment's mean, held over the segment
                    ax.stairs(
                        values,
                        t_knots,
                        color=_COMMANDED,
                        lw=1.4,
                        baseline=None,
                        label="commanded (each knot segment's mean)" if first else None,
                    )
            peak = max(peak, float(np.max(np.abs(values), initial=0.0)))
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
    flat[0].legend(loc="lower left", fontsize=7)
    flat[-1].axis("off")
    axes[-2, 1].xaxis.set_tick_params(labelbottom=True)
    for ax in (axes[-1, 0], axes[-2, 1]):
        ax.set_xlabel(TIME_LABEL)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path, hspace=0.3, wspace=0.25, bottom=0.06, top=0.92)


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
