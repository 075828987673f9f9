"""The demo runner: the paper's experiment through the whole stack, as a user's program.

Steps (a failure names the step it happened in):

1. *prepare*: the output folder is created, or its previous outputs (``can.log``, ``bag/``,
   ``logs/``, ``summary.json``, the PNGs) are removed;
2. *bringup*: the stack of the demo's bring-up file is started (:mod:`hybrid_bringup.bringup`)
   with the driver's ``can_log`` at ``OUT/can.log``, the recorder writing ``OUT/bag`` and the
   processes' output in ``OUT/logs/``, and waited for through DDS;
3. *driver*: unless the file autostarts it, the driver is configured, activated and homed by
   ``~/init``; the runner waits for ``/joint_states``;
4. *move <name>*: each goal of :func:`~.experiment.experiment_moves` is sent through the
   trajectory_server's ``~/move_linear`` action and waited for, one at a time; a line per
   move shows the feedback's progress; each ends as a :class:`~.outcome.MoveOutcome`;
5. *stop*: the stack is stopped in order (the bag closed, the CAN log complete);
6. *report*: ``hybrid_bringup.demo.report.write_report`` writes the plots and
   ``summary.json``; a short table is printed.

The ROS part (action client) is thin; what to send and how to show it are in
:mod:`.experiment` and :mod:`.progress`.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import shutil
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import numpy as np

from ..bringup.config import BringupConfig
from ..errors import BringupError, DemoError, Interrupted
from .experiment import TIME_LAW, Move
from .outcome import MoveOutcome
from .progress import ProgressLine, summary_table

__all__ = ["DemoResult", "prepare_output", "run_demo", "OUTPUTS"]

#: What a previous run left in the output folder, removed before a new run.
OUTPUTS = ("can.log", "bag", "logs", "summary.json")
#: Exit statuses of the demo.
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
#: s, longest wait for a goal's acceptance.
GOAL_RESPONSE_TIMEOUT = 10.0
#: s, on top of the planned duration: start delay, settling, the result's way back.
RESULT_MARGIN = 20.0


@dataclass
class DemoResult:
    """What a run of the demo did.

    Attributes:
        exit_code: 0, or the status the demo exits with.
        failed_step: the step that failed ("" when none).
        error: its message.
        moves: the outcome of each goal sent.
        summary: the report's summary (empty when it was not written).
        wall_time: s, the whole run.
    """

    exit_code: int = EXIT_OK
    failed_step: str = ""
    error: str = ""
    moves: List[MoveOutcome] = dataclasses.field(default_factory=list)
    summary: Dict[str, Any] = dataclasses.field(default_factory=dict)
    wall_time: float = 0.0


def prepare_output(out_dir: Path, log: Callable[[str], None] = print) -> None:
    """Create ``out_dir``, or remove what a previous run wrote there (and say so).

    Only the demo's own outputs are removed (:data:`OUTPUTS` and ``*.png``); other files stay.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise DemoError(f"{out_dir} exists and is not a folder")
    old = [out_dir / name for name in OUTPUTS if (out_dir / name).exists()]
    old += sorted(out_dir.glob("*.png")) if out_dir.is_dir() else []
    if old:
        log(f"demo: {out_dir} has a previous run's outputs: replacing them")
    for path in old:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
    out_dir.mkdir(parents=True, exist_ok=True)


def demo_config(config: BringupConfig, out_dir: Path) -> BringupConfig:
    """The demo's bring-up file with this run's bag and log folders."""
    record = dataclasses.replace(config.record, output=str(out_dir / "bag"))
    return dataclasses.replace(config, record=record, log_dir=str(out_dir / "logs"))


class _Steps:
    """The current step's name, for the failure message."""

    def __init__(self, log: Callable[[str], None]):
        self.name = ""
        self.log = log

    def __call__(self, name: str) -> None:
        self.name = name


def run_demo(
    config: BringupConfig,
    out_dir: Path,
    moves: List[Move],
    stop: threading.Event,
    robot: Any,
    log: Callable[[str], None] = print,
    probe: Optional[Any] = None,
) -> DemoResult:
    """Run the experiment; never raises for a failed step (see :class:`DemoResult`).

    Args:
        config: the demo's bring-up file (checked).
        out_dir: the output folder (made absolute).
        moves: the goals, in order.
        stop: set by SIGINT / SIGTERM: the run stops the stack and ends.
        robot: the kinematics (poses of the measured joints, the report's forward kinematics).
        log: where the demo's lines go.
        probe: the :class:`~..bringup.readiness.StackProbe` that checked the graph (closed
            at the end); None: one is made (named :func:`~..bringup.graph.probe_name`).
    """
    from ..bringup.graph import probe_name
    from ..bringup.processes import Supervisor
    from ..bringup.readiness import StackProbe

    started = time.monotonic()
    result = DemoResult()
    step = _Steps(log)
    out_dir = out_dir.resolve()
    can_log = out_dir / "can.log"
    supervisor: Optional[Supervisor] = None
    try:
        step("prepare")
        prepare_output(out_dir, log)
        config = demo_config(config, out_dir)
        step("bringup")
        log(f"demo: starting the stack ({config.transport.kind}), logs in {out_dir}/logs")
        supervisor = Supervisor(
            config, extra_parameters={"driver": {"can_log": str(can_log)}}, log=lambda _: None
        )
        if probe is None:
            probe = StackProbe(probe_name("demo"), stop, namespace=config.namespace)
        supervisor.start()
        took = probe.wait_until_up(supervisor)
        log(
            "demo: the stack is up ("
            + ", ".join(f"{name} {seconds:.1f} s" for name, seconds in took.items())
            + ")"
        )
        client = _Client(probe, config.namespace, robot)
        step("driver")
        client.init_driver()
        for i, move in enumerate(moves):
            step(f"move {move.name}")
            outcome = client.move(move, f"move {i + 1}/{len(moves)} {move.name:<13}")
            result.moves.append(outcome)
            if not outcome.succeeded:
                raise DemoError(f"error code {outcome.error_code}: {outcome.message}")
        step("stop")
        client.close()
        stopping = time.monotonic()
        report = supervisor.stop()
        if not report.clean:
            bad = {n: c for n, c in report.returncodes.items() if c != 0}
            raise DemoError(f"not every process stopped cleanly (exit statuses {bad})")
        log(
            "demo: the stack stopped (drives halted and powered off, bus closed"
            + (", bag closed" if config.record.enabled else "")
            + f") in {time.monotonic() - stopping:.1f} s"
        )
        step("report")
        reporting = time.monotonic()
        result.summary = _write_report(out_dir, can_log, result.moves, robot)
        log(f"demo: report written in {time.monotonic() - reporting:.1f} s")
    except Interrupted:
        result.exit_code, result.failed_step = EXIT_INTERRUPTED, step.name
        result.error = "interrupted (SIGINT / SIGTERM)"
    except (BringupError, OSError) as exc:
        result.exit_code, result.failed_step, result.error = EXIT_FAILED, step.name, str(exc)
    finally:
        if supervisor is not None:
            supervisor.stop()
        if probe is not None:
            probe.close()
    result.wall_time = time.monotonic() - started
    return result


def _write_report(out_dir: Path, can_log: Path, moves: List[MoveOutcome], robot: Any) -> Dict:
    try:  # the report modules (plots, summary) are imported only now: matplotlib is slow
        write_report = importlib.import_module("hybrid_bringup.demo.report").write_report
    except (ImportError, AttributeError) as exc:
        raise DemoError(f"hybrid_bringup.demo.report is not available ({exc})") from None
    try:
        return dict(write_report(out_dir, can_log, moves, robot=robot))
    except BringupError:
        raise
    except Exception as exc:  # the report's own failure, named with its type
        raise DemoError(f"{type(exc).__name__}: {exc}") from None


class _Client:
    """The runner's DDS side: the driver's ~/init and the trajectory_server's MoveLinear."""

    def __init__(self, probe: Any, namespace: str, robot: Any):
        from lifecycle_msgs.srv import GetState  # type: ignore[import-untyped]
        from rclpy.action import ActionClient
        from sensor_msgs.msg import JointState  # type: ignore[import-untyped]
        from std_srvs.srv import Trigger  # type: ignore[import-untyped]

        from hybrid_interfaces.action import MoveLinear  # type: ignore[import-untyped]

        self.probe = probe
        self.robot = robot
        self.joint_states: List[Any] = []
        node = probe.node
        driver = f"{namespace}/epos2_driver"
        self._sub = node.create_subscription(
            JointState, f"{namespace}/joint_states", self._on_joint_states, 10
        )
        self.get_state = node.create_client(GetState, f"{driver}/get_state")
        self.init = node.create_client(Trigger, f"{driver}/init")
        self.action = ActionClient(node, MoveLinear, f"{namespace}/trajectory_server/move_linear")
        self._types = (GetState, Trigger, MoveLinear)
        self._feedback: Optional[tuple] = None

    def _on_joint_states(self, msg: Any) -> None:
        self.joint_states.append(msg)
        del self.joint_states[:-5]

    def close(self) -> None:
        self.action.destroy()
        node = self.probe.node
        node.destroy_client(self.get_state)
        node.destroy_client(self.init)
        node.destroy_subscription(self._sub)

    def init_driver(self) -> None:
        GetState, Trigger, _ = self._types
        probe = self.probe
        probe.wait_for(self.get_state.service_is_ready, 10.0, "driver's ~/get_state")
        state = probe.call(self.get_state, GetState.Request(), 10.0, "driver's ~/get_state")
        if state.current_state.label != "active":
            probe.wait_for(self.init.service_is_ready, 10.0, "driver's ~/init")
            reply = self._call_once(self.init, Trigger.Request(), 60.0, "driver's ~/init")
            if not reply.success:
                raise DemoError(f"~/init failed: {reply.message}")
        probe.wait_for(lambda: bool(self.joint_states), 10.0, "/joint_states")
        probe.wait_for(self.action.server_is_ready, 10.0, "the move_linear action server")

    def _call_once(self, client: Any, request: Any, timeout: float, what: str) -> Any:
        future = client.call_async(request)
        end = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > end:
                raise DemoError(f"{what}: no answer within {timeout:g} s")
            self.probe.spin_once(0.05)
        return future.result()

    def current_pose(self) -> np.ndarray:
        positions = np.asarray(self.joint_states[-1].position, dtype=float)
        return np.asarray(self.robot.forward(positions), dtype=float)

    def move(self, move: Move, label: str) -> MoveOutcome:
        """Send ``move`` and wait for its result; its outcome (also when it failed)."""
        from hybrid_kinematics.rotations import matrix_to_quaternion

        _, _, MoveLinear = self._types
        goal = MoveLinear.Goal()
        goal.target.header.frame_id = "base_link"
        p, o = goal.target.pose.position, goal.target.pose.orientation
        p.x, p.y, p.z = (float(v) for v in move.goal_pose[:3, 3])
        o.x, o.y, o.z, o.w = (float(v) for v in matrix_to_quaternion(move.goal_pose[:3, :3]))
        goal.time_law = TIME_LAW  # scalings and period 0: the server's defaults (demo.yaml)
        start_pose = self.current_pose()
        progress = ProgressLine(f"{label} ({move.length:.3f} m)")
        sent_at = time.time()
        self._feedback = None

        def on_feedback(message: Any) -> None:
            if message.feedback.time_left >= 0.0:  # -1 while the server plans
                self._feedback = (time.monotonic(), float(message.feedback.time_left))
            progress.update(message.feedback.progress)

        future = self.action.send_goal_async(goal, feedback_callback=on_feedback)
        try:
            self._wait(future, GOAL_RESPONSE_TIMEOUT, "the goal's acceptance")
            handle = future.result()
            if not handle.accepted:
                raise DemoError("the trajectory_server rejected the goal")
            result_future = handle.get_result_async()
            self._wait(result_future, None, "the goal's result")
        except BaseException:
            progress.finish("stopped")
            raise
        ended_at = time.time()
        response = result_future.result()
        res = response.result
        succeeded = response.status == 4 and res.error_code == MoveLinear.Result.SUCCESS
        progress.update(1.0 if succeeded else progress.fraction)
        progress.finish(
            f"done in {ended_at - sent_at:.1f} s (planned {res.duration:.2f} s)"
            if succeeded
            else f"FAILED: {res.message}"
        )
        return MoveOutcome(
            name=move.name,
            start_pose=start_pose,
            goal_pose=np.asarray(move.goal_pose, dtype=float),
            sent_at=sent_at,
            ended_at=ended_at,
            succeeded=succeeded,
            error_code=int(res.error_code),
            message=str(res.message),
            planned_duration=float(res.duration) if res.duration > 0 else math.nan,
            final_joints=[float(v) for v in res.final_joint_state.position],
            tool_position_error=float(res.tool_position_error),
            tool_orientation_error=float(res.tool_orientation_error),
            trajectory_seq=int(res.trajectory_seq),
        )

    def _wait(self, future: Any, timeout: Optional[float], what: str) -> None:
        """Spin until ``future`` is done.

        Without ``timeout`` (a goal's result): until the latest feedback's ``time_left`` plus
        :data:`RESULT_MARGIN` (at most 10 min before the first feedback).
        """
        end = time.monotonic() + (timeout if timeout is not None else 600.0)
        while not future.done():
            self.probe.spin_once(0.05)
            if timeout is None and self._feedback is not None:
                received, time_left = self._feedback
                end = min(end, received + time_left + RESULT_MARGIN)
            if time.monotonic() > end:
                raise DemoError(f"{what}: not within the time allowed")


def format_summary(result: DemoResult) -> str:
    """The short table printed at the end: one row per move, then the report's key numbers.

    "final error" is summary.json's ``final_position_error_m`` (the drives' last position
    before the result, from the CAN log): the same number in both places ("-" without a
    report). The action result's own error is ``result_tool_position_error_m`` there.
    """
    moves = (result.summary or {}).get("moves") or {}
    rows = []
    for m in result.moves:
        length = float(np.linalg.norm(m.goal_pose[:3, 3] - m.start_pose[:3, 3]))
        final = (moves.get(m.name) or {}).get("final_position_error_m")
        rows.append(
            [
                m.name,
                f"{length * 1000:.1f}",
                "-" if math.isnan(m.planned_duration) else f"{m.planned_duration:.2f}",
                f"{m.ended_at - m.sent_at:.2f}",
                f"{final * 1000:.4f}" if final is not None else "-",
                "ok" if m.succeeded else f"FAILED ({m.error_code})",
            ]
        )
    text = summary_table(
        rows, ["move", "length mm", "planned s", "wall s", "final error mm", "result"]
    )
    summary = result.summary
    if summary:
        text += "\n" + "\n".join(_summary_lines(summary))
    return text


def _summary_lines(summary: Dict[str, Any]) -> List[str]:
    """The report's key numbers (summary.json has them all)."""
    lines = []
    frames = summary.get("frames") or {}
    if frames:
        lines.append(
            f"CAN frames: {frames.get('total')} ({frames.get('sent')} sent by the master, "
            f"{frames.get('received')} by the drives)"
        )
    points = summary.get("pvt_points")
    if isinstance(points, dict) and points:
        values = sorted(set(points.values()))
        lines.append(f"PVT points per drive: {', '.join(str(v) for v in values)}")
    if "buffer_underflows" in summary:
        lines.append(f"buffer underflows: {summary['buffer_underflows']}")
    deviation = summary.get("largest_deviation") or {}
    if deviation:
        commanded, actual = deviation.get("commanded_m"), deviation.get("actual_m")
        lines.append(
            "largest deviation from the line: commanded "
            + (f"{commanded * 1000:.4f} mm" if commanded is not None else "-")
            + ", simulated actual "
            + (f"{actual * 1000:.4f} mm" if actual is not None else "-")
        )
    return lines


def print_result(result: DemoResult, out_dir: Path, log: Callable[[str], None] = print) -> None:
    """The end of the demo's output: the table, and the failure (naming its step) if any."""
    if result.moves:
        log(format_summary(result))
    if result.exit_code == EXIT_OK:
        log(f"demo: done in {result.wall_time:.1f} s; outputs in {out_dir}")
    elif result.exit_code == EXIT_INTERRUPTED:
        log(
            f"demo: interrupted during step '{result.failed_step}': the stack is stopped, "
            f"no report written"
        )
    else:
        log(f"demo: FAILED at step '{result.failed_step}': {result.error}")
        print(f"demo: error: step '{result.failed_step}': {result.error}", file=sys.stderr)
