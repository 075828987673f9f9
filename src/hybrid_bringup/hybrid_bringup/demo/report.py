"""The demo's report: ``can.log`` and the moves in, PNG plots and ``summary.json`` out.

:func:`write_report` is what the demo runner calls once the moves have ended and the driver
has closed the log::

    summary = write_report(out_dir, out_dir / "can.log", moves)

It reads the log (:mod:`.can_log`), decodes the PVT records and the drives' status
(:mod:`.pvt`, :mod:`.analysis`), writes the plots of the line move (:mod:`.plots`,
:mod:`.snapshots`) and ``summary.json`` (:mod:`.summary`, which documents every key), and
returns the summary. The line move is the move named ``"line"``, else the longest straight
move. Pure Python (numpy, matplotlib on Agg, the kinematics): no ROS.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from hybrid_kinematics import HybridRobot, load_robot

from ..errors import AnalysisError, ReportError
from .analysis import LogAnalysis, MoveAnalysis, analyse
from .can_log import DEFAULT_MASTER_NODE_ID, read_can_log
from .outcome import MoveOutcome
from .plots import (
    plot_accelerations,
    plot_leg_strokes,
    plot_line_deviation,
    plot_serial_joints,
    plot_velocities,
)
from .snapshots import plot_snapshots
from .summary import build_summary, write_summary

__all__ = ["LINE_MOVE", "PLOT_FILES", "SUMMARY_FILE", "line_move", "write_report"]

#: The name of the line move in the runner's outcomes.
LINE_MOVE = "line"
#: summary.json's file name.
SUMMARY_FILE = "summary.json"
#: The plots and their PNG file names.
PLOT_FILES: Dict[str, str] = {
    "joints_serial": "fig10a_serial_joints.png",
    "joints_legs": "fig10b_leg_strokes.png",
    "line_deviation": "line_deviation.png",
    "velocities": "joint_velocities.png",
    "accelerations": "joint_accelerations.png",
    "snapshots": "fig7_snapshots.png",
}


def line_move(analysis: LogAnalysis) -> MoveAnalysis:
    """The move called :data:`LINE_MOVE`, else the longest straight move with knots.

    Raises:
        AnalysisError: no move sent any PVT knot.
    """
    with_knots = [m for m in analysis.moves if m.commanded_joints.shape[0] > 1]
    for m in with_knots:
        if m.name == LINE_MOVE:
            return m
    straight = [m for m in with_knots if m.outcome.straight] or with_knots
    if not straight:
        raise AnalysisError(
            "no move sent PVT knots in its [sent_at, ended_at] window: nothing to plot (are "
            "the log's timestamps and the moves' times of one clock?)"
        )

    def length(m: MoveAnalysis) -> float:
        a = np.asarray(m.outcome.start_pose, dtype=float)[:3, 3]
        b = np.asarray(m.outcome.goal_pose, dtype=float)[:3, 3]
        return float(np.linalg.norm(b - a))

    return max(straight, key=length)


def _unique_names(moves: Sequence[MoveOutcome]) -> List[MoveOutcome]:
    """The moves with names made unique (``home``, ``home_2``...) for summary.json's keys."""
    from dataclasses import replace

    seen: Dict[str, int] = {}
    out = []
    for m in moves:
        n = seen.get(m.name, 0) + 1
        seen[m.name] = n
        out.append(m if n == 1 else replace(m, name=f"{m.name}_{n}"))
    return out


def write_report(
    out_dir: Union[str, Path],
    can_log: Union[str, Path],
    moves: Sequence[MoveOutcome],
    robot: Optional[HybridRobot] = None,
    *,
    node_ids: Optional[Sequence[int]] = None,
    master_node_id: int = DEFAULT_MASTER_NODE_ID,
    snapshots: int = 5,
) -> Dict[str, Any]:
    """Analyse ``can_log`` against ``moves``; write the plots and summary.json to ``out_dir``.

    Args:
        out_dir: the folder to write into (created if missing).
        can_log: the driver's candump -L log of the run.
        moves: the moves in run order (times in the log's time base, ``time.time()``).
        robot: the kinematics; None loads the shipped description (``load_robot()``).
        node_ids: the drive of each joint (default the driver's ``[1..7]``).
        master_node_id: the master's node id (default the driver's 127).
        snapshots: robots drawn in the Fig. 7 snapshots.

    Returns:
        The summary (what summary.json holds; keys in :mod:`.summary`).

    Raises:
        CanLogError: the log cannot be read or has a malformed line (its number named).
        PvtDecodeError: the PVT records are not the drives' lockstep streams.
        AnalysisError: no moves, a bad move, or nothing to plot.
        ReportError: the output folder or a file cannot be written.
    """
    if not moves:
        raise AnalysisError("no moves given: nothing to report")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"cannot create {out}: {exc.strerror or exc}") from None
    robot = load_robot() if robot is None else robot
    log = read_can_log(can_log, master_node_id=master_node_id)
    analysis = analyse(log, _unique_names(moves), robot, node_ids)
    line = line_move(analysis)
    s, g = (
        np.asarray(T, dtype=float)[:3, 3]
        for T in (line.outcome.start_pose, line.outcome.goal_pose)
    )
    try:
        plot_serial_joints(analysis, line, out / PLOT_FILES["joints_serial"])
        plot_leg_strokes(analysis, line, out / PLOT_FILES["joints_legs"])
        plot_line_deviation(line, out / PLOT_FILES["line_deviation"])
        plot_velocities(analysis, line, out / PLOT_FILES["velocities"])
        plot_accelerations(analysis, line, out / PLOT_FILES["accelerations"])
        plot_snapshots(
            robot,
            line.commanded_joints,
            out / PLOT_FILES["snapshots"],
            snapshots=snapshots,
            line=np.array([s, g]),
            tool_positions=line.commanded_tool[:, :3, 3],
        )
    except OSError as exc:
        raise ReportError(f"cannot write the plots into {out}: {exc.strerror or exc}") from None
    summary = build_summary(analysis, Path(can_log).name, PLOT_FILES, line)
    write_summary(out / SUMMARY_FILE, summary)
    return summary
