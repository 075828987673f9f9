"""``summary.json``: the demo's numbers, one JSON object (SI units; unknown values are null).

Top-level keys (:data:`SUMMARY_KEYS`):

================================  =======  ====================================================
key                               unit     meaning
================================  =======  ====================================================
``format``                        -        ``"hybrid_bringup.demo.summary/1"``
``can_log``                       -        the log's file name (in the same folder)
``log_start_time_s``              s        first frame's time (``time.time()``, Unix epoch)
``log_duration_s``                s        last frame's time minus the first's
``nodes``                         -        CANopen node id of each joint's drive
``frames``                        frames   ``total``; ``sent`` (by the master), ``received``
                                           (all others); ``sent_by_kind``,
                                           ``received_by_kind`` (SYNC, NMT, RPDO1..4,
                                           SDO requests, master heartbeat / TPDO1..4, EMCY,
                                           SDO responses, drive heartbeats)
``pvt_points``                    records  PVT records (0x20C1 by RPDO1) per joint, end
                                           records apart
``pvt_end_records``               records  end-of-sequence records (time 0) per joint
``pvt_records_outside_moves``     records  PVT records outside every move's
                                           ``[sent_at, ended_at]`` (0: one time base)
``buffer_underflows``             events   EMCY 0xFF0C whose buffer status says underflow
``underflow_status_reports``      frames   status TPDOs with the buffer underflow error bit
``emcy``                          -        every EMCY: ``node``, ``time_s`` (from the log's
                                           start), ``code`` (hex), ``description``
``largest_deviation``             m        over the straight moves: ``commanded_m`` (PVT
                                           knots), ``actual_m`` (simulated drives), ``move``
                                           (where the actual one is)
``moves``                         -        one object per move, by name, in run order (below)
``plots``                         -        PNG file names (same folder) by plot
``paper``                         m, rad   what the paper gives beside ours: ``source``;
                                           ``half_line_m`` (``paper``, ``run``); ``joints``,
                                           per joint: ``paper_range``, ``description_range``,
                                           ``line_range`` (the line move's knots),
                                           ``paper_home``, ``description_home``,
                                           ``line_at_home`` (the knots where the tool passes
                                           the home pose's y); null where the paper gives
                                           nothing (tool_roll's range, leg_b's home)
================================  =======  ====================================================

Keys of each move:

==============================================  =======  =====================================
key                                             unit     meaning
==============================================  =======  =====================================
``succeeded``, ``error_code``, ``message``      -        the action's result
``straight``                                    -        commanded along the straight segment
``start_position_m``, ``goal_position_m``       m        tool0 [x, y, z] in base_link
``planned_duration_s``                          s        the planned trajectory's duration
``wall_duration_s``                             s        goal sent -> result received
``knots_duration_s``                            s        time span of the PVT knots sent (the
                                                         driver's hold knots before the
                                                         motion included)
``pvt_points``                                  records  per joint, end records apart
``pvt_sequences``                               -        PVT sequences (streams) sent
``frames_sent``, ``frames_sent_by_kind``        frames   the master's frames during the move
``buffer_underflows``                           events   underflow EMCYs during the move
``commanded_max_deviation_m``                   m        largest distance of a PVT knot's tool0
                                                         (scaling + FK) from the segment
``actual_max_deviation_m``                      m        the same for the simulated drives'
                                                         position actual values (per SYNC)
``actual_median_deviation_m``,                  m        median and 99th percentile of those
``actual_p99_deviation_m``                               (the maximum is one sample: a drive
                                                         held up by the loaded simulator)
``commanded_max_orientation_deviation_rad``     rad      largest rotation from the constant
                                                         orientation (null if it changes)
``actual_max_orientation_deviation_rad``        rad      the same, simulated actual
``final_position_error_m``                      m        last actual sample (at or before the
                                                         result) vs the goal pose; the demo's
                                                         table prints this one
``final_orientation_error_rad``                 rad      last actual sample vs the goal pose
``commanded_final_position_error_m``            m        last knot vs the goal pose
``commanded_final_orientation_error_rad``       rad      last knot vs the goal pose
``result_tool_position_error_m``                m        the action result's: the server's
                                                         first /joint_states inside the goal
                                                         tolerances after the driver's end
                                                         (earlier, so it can be larger)
``result_tool_orientation_error_rad``           rad      the action result's
``actual_samples``                              samples  SYNC samples in the move
``trajectory_seq``                              -        the driver's trajectory number
``sent_at_s``, ``ended_at_s``                   s        Unix time the goal was sent / ended
==============================================  =======  =====================================
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Union

import numpy as np

from ..errors import ReportError
from . import paper as paper_values
from .analysis import LogAnalysis, MoveAnalysis

__all__ = ["FORMAT", "SUMMARY_KEYS", "MOVE_KEYS", "build_summary", "write_summary", "to_json"]

FORMAT = "hybrid_bringup.demo.summary/1"
#: The top-level keys of summary.json.
SUMMARY_KEYS = (
    "format",
    "can_log",
    "log_start_time_s",
    "log_duration_s",
    "nodes",
    "frames",
    "pvt_points",
    "pvt_end_records",
    "pvt_records_outside_moves",
    "buffer_underflows",
    "underflow_status_reports",
    "emcy",
    "largest_deviation",
    "moves",
    "plots",
    "paper",
)
#: The keys of each move.
MOVE_KEYS = (
    "succeeded",
    "error_code",
    "message",
    "straight",
    "start_position_m",
    "goal_position_m",
    "planned_duration_s",
    "wall_duration_s",
    "knots_duration_s",
    "pvt_points",
    "pvt_sequences",
    "frames_sent",
    "frames_sent_by_kind",
    "buffer_underflows",
    "commanded_max_deviation_m",
    "actual_max_deviation_m",
    "actual_median_deviation_m",
    "actual_p99_deviation_m",
    "commanded_max_orientation_deviation_rad",
    "actual_max_orientation_deviation_rad",
    "final_position_error_m",
    "final_orientation_error_rad",
    "commanded_final_position_error_m",
    "commanded_final_orientation_error_rad",
    "result_tool_position_error_m",
    "result_tool_orientation_error_rad",
    "actual_samples",
    "trajectory_seq",
    "sent_at_s",
    "ended_at_s",
)


def to_json(value: Any) -> Any:
    """``value`` with NumPy scalars and arrays as plain Python, non-finite floats as None."""
    if isinstance(value, Mapping):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def _percentile(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if values.size else math.nan


def _move(move: MoveAnalysis) -> Dict[str, Any]:
    o = move.outcome
    final_p, final_r = move.final_error
    cmd_p, cmd_r = move.commanded_final_error
    return {
        "succeeded": o.succeeded,
        "error_code": o.error_code,
        "message": o.message,
        "straight": o.straight,
        "start_position_m": np.asarray(o.start_pose, dtype=float)[:3, 3],
        "goal_position_m": np.asarray(o.goal_pose, dtype=float)[:3, 3],
        "planned_duration_s": o.planned_duration,
        "wall_duration_s": o.ended_at - o.sent_at,
        "knots_duration_s": move.planned_duration_from_knots,
        "pvt_points": move.pvt_points,
        "pvt_sequences": len(move.knots),
        "frames_sent": move.frames_sent,
        "frames_sent_by_kind": move.frames_sent_by_kind,
        "buffer_underflows": move.underflows,
        "commanded_max_deviation_m": move.commanded_max_deviation,
        "actual_max_deviation_m": move.actual_max_deviation,
        "actual_median_deviation_m": _percentile(move.actual_deviation, 50.0),
        "actual_p99_deviation_m": _percentile(move.actual_deviation, 99.0),
        "commanded_max_orientation_deviation_rad": move.commanded_max_orientation_deviation,
        "actual_max_orientation_deviation_rad": move.actual_max_orientation_deviation,
        "final_position_error_m": final_p,
        "final_orientation_error_rad": final_r,
        "commanded_final_position_error_m": cmd_p,
        "commanded_final_orientation_error_rad": cmd_r,
        "result_tool_position_error_m": o.tool_position_error,
        "result_tool_orientation_error_rad": o.tool_orientation_error,
        "actual_samples": int(move.actual.times.size),
        "trajectory_seq": o.trajectory_seq,
        "sent_at_s": o.sent_at,
        "ended_at_s": o.ended_at,
    }


def _largest(analysis: LogAnalysis) -> Dict[str, Any]:
    straight = [m for m in analysis.moves if m.outcome.straight]
    cmd = [m.commanded_max_deviation for m in straight if math.isfinite(m.commanded_max_deviation)]
    act = [
        (m.actual_max_deviation, m.name) for m in straight if math.isfinite(m.actual_max_deviation)
    ]
    worst = max(act) if act else (math.nan, None)
    return {
        "commanded_m": max(cmd) if cmd else math.nan,
        "actual_m": worst[0],
        "move": worst[1],
    }


def _at_home(analysis: LogAnalysis, line: MoveAnalysis) -> np.ndarray:
    """(J,) the line move's commanded joints where its tool passes the home pose's y."""
    y = line.commanded_tool[:, 1, 3]
    q = line.commanded_joints
    if y.size < 2 or not (y.min() <= analysis.home_tool_y <= y.max()):
        return np.full(q.shape[1], math.nan)
    ys, rows = np.unique(y, return_index=True)
    return np.array([np.interp(analysis.home_tool_y, ys, q[rows, j]) for j in range(q.shape[1])])


def _paper(analysis: LogAnalysis, line: Optional[MoveAnalysis]) -> Dict[str, Any]:
    names = analysis.joint_map.joint_names
    n = len(names)
    q = line.commanded_joints if line is not None else np.empty((0, n))
    home = _at_home(analysis, line) if line is not None else np.full(n, math.nan)
    joints = {}
    for j, name in enumerate(names):
        rng = paper_values.JOINT_RANGES.get(name)
        joints[name] = {
            "paper_range": list(rng) if rng is not None else None,
            "description_range": [analysis.position_lower[j], analysis.position_upper[j]]
            if analysis.position_lower
            else None,
            "line_range": [float(q[:, j].min()), float(q[:, j].max())] if q.size else None,
            "paper_home": paper_values.HOME_JOINTS.get(name),
            "description_home": analysis.home_joints[j] if analysis.home_joints else None,
            "line_at_home": home[j],
        }
    half = math.nan
    if line is not None:
        a = np.asarray(line.outcome.start_pose, dtype=float)[:3, 3]
        b = np.asarray(line.outcome.goal_pose, dtype=float)[:3, 3]
        half = float(np.linalg.norm(b - a)) / 2.0
    return {
        "source": paper_values.SOURCE,
        "half_line_m": {"paper": paper_values.HALF_LINE, "run": half},
        "joints": joints,
    }


def build_summary(
    analysis: LogAnalysis,
    can_log_name: str,
    plots: Mapping[str, str],
    line: Optional[MoveAnalysis] = None,
) -> Dict[str, Any]:
    """The summary of ``analysis`` as JSON-ready values (keys of :data:`SUMMARY_KEYS`).

    Args:
        analysis: the analysed log.
        can_log_name: the log's file name, as written into the summary.
        plots: plot name -> PNG file name.
        line: the line move (the paper's comparison: its joint ranges and home crossing).
    """
    received = sum(analysis.received_by_kind.values())
    summary = {
        "format": FORMAT,
        "can_log": can_log_name,
        "log_start_time_s": analysis.log_start,
        "log_duration_s": analysis.log_end - analysis.log_start,
        "nodes": analysis.nodes,
        "frames": {
            "total": analysis.frames_total,
            "sent": analysis.frames_sent,
            "received": received,
            "sent_by_kind": analysis.sent_by_kind,
            "received_by_kind": analysis.received_by_kind,
        },
        "pvt_points": analysis.pvt_points,
        "pvt_end_records": analysis.end_records,
        "pvt_records_outside_moves": analysis.pvt_outside_moves,
        "buffer_underflows": len(analysis.underflows),
        "underflow_status_reports": analysis.underflow_reports,
        "emcy": [
            {
                "node": e.node,
                "time_s": e.timestamp - analysis.log_start,
                "code": f"0x{e.code:04X}",
                "description": e.description,
            }
            for e in analysis.emcy
        ],
        "largest_deviation": _largest(analysis),
        "moves": {m.name: _move(m) for m in analysis.moves},
        "plots": dict(plots),
        "paper": _paper(analysis, line),
    }
    return to_json(summary)


def write_summary(path: Union[str, Path], summary: Mapping[str, Any]) -> Path:
    """Write ``summary`` as indented JSON (NaN never written: null).

    Raises:
        ReportError: the file cannot be written.
    """
    out = Path(path)
    try:
        out.write_text(json.dumps(to_json(summary), indent=2, allow_nan=False) + "\n")
    except OSError as exc:
        raise ReportError(f"cannot write {out}: {exc.strerror or exc}") from None
    return out
