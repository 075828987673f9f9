"""The whole robot: Exechon module + ZYZ wrist + tool roll (:class:`HybridRobot`).

Forward kinematics (conventions §3):

    ^O H_E = ^O H_P(alpha, beta, h) . Trans(h_x, 0, h_z) . Rz(th1) Ry(th2) Rz(th3)
             . (^E H_W)^-1 . Rz(th4)

with ^E H_W = [Ry(Theta) | (e_x^S, 0, e_z^S)]. The inverse (Algorithm 1) goes the other way:
^O H_W = ^O H_E . Rz(-th4) . ^E H_W gives the wrist centre S (its origin), S gives
(alpha, beta, h) in closed form, and R_PW = R_OP^T R_OW gives the wrist angles.

Joint vectors always have seven entries in the conventions' order:
leg_a, leg_b, leg_c (m), wrist_1, wrist_2, wrist_3, tool_roll (rad).

Batch versions (N rows in numpy, no Python loop over the rows) for planners:
:meth:`HybridRobot.inverse_many` / :meth:`HybridRobot.inverse_many_detailed`,
:meth:`HybridRobot.forward_many`, :meth:`HybridRobot.forward_platform_many`,
:meth:`HybridRobot.jacobian_many`, :meth:`HybridRobot.joint_rates_many` and
:meth:`HybridRobot.inverse_condition_many`. They validate shapes (raising) but flag bad rows
(NaN, ``ok``/``converged`` False, condition 0) instead of raising for them.

Also here: :class:`IKSolution`, the answer of :meth:`HybridRobot.inverse`, :class:`BatchIK`,
the answer of :meth:`HybridRobot.inverse_many_detailed`, and :func:`load_robot`.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from hybrid_description import (
    JOINT_COUNT,
    JOINT_NAMES,
    JointLimit,
    RobotDescription,
    load_description,
)
from hybrid_description.urdf import PASSIVE_JOINTS

from . import jacobian as _jac
from .errors import ForwardKinematicsError, InvalidJointsError, InvalidPoseError, UnreachableError
from .exechon import WORKING_MODES, ExechonModule, FloatVector, PlatformPose
from .rotations import (
    ROTATION_TOLERANCE,
    check_rigid_transform,
    rot_y,
    rot_z,
    transform,
    zyz_to_matrix,
)
from .violations import LIMIT_TOLERANCE, LimitViolation, check_joint
from .wrist import SINGULAR_TOLERANCE, solve_wrist, zyz_branches

__all__ = ["BatchIK", "HybridRobot", "IKSolution", "load_robot", "TOOL_ROLL_SAMPLES"]

#: Samples of tool_roll tried when the solver chooses it (``tool_roll=None``).
TOOL_ROLL_SAMPLES = 181

#: Rows per block of :meth:`HybridRobot.inverse_many_detailed` (temporaries stay in cache).
_INVERSE_BLOCK = 8192

#: The serial joints (wrist_1, wrist_2, wrist_3, tool_roll): indices in a joint vector.
_SERIAL = range(3, JOINT_COUNT)


def load_robot(path: Optional[str] = None) -> "HybridRobot":
    """A :class:`HybridRobot` from a robot description file.

    Args:
        path: the robot.yaml (default: hybrid_description's shipped one).

    Raises:
        DescriptionError: the file is not a valid robot description (every bad key named).
        FileNotFoundError: no file at ``path``, or no shipped robot.yaml.
    """
    return HybridRobot(load_description(path))


class BatchIK(NamedTuple):
    """The answer of :meth:`HybridRobot.inverse_many_detailed`, one row per pose.

    Attributes:
        joints: (N, 7) joints; NaN where the pose is invalid or out of reach of the closed form.
        ok: (N,) bool, True where the pose is reached inside every limit.
        platform: (N, 3) (alpha, beta, h); NaN where ``joints`` is.
    """

    joints: np.ndarray
    ok: np.ndarray
    platform: np.ndarray


class IKSolution:
    """A solution of the inverse kinematics.

    Attributes:
        joints: (7,) ndarray in the conventions' order.
        platform: (alpha, beta, h) of the Exechon module.
        working_mode: (delta1, delta2) used.
        wrist_branch: 1 or 2 (Algorithm 1's branches), 0 when the wrist is singular.
        wrist_singular: True when r33 = +-1 (wrist axes 1 and 3 aligned).
    """

    def __init__(
        self,
        robot: "HybridRobot",
        joints: np.ndarray,
        platform: PlatformPose,
        working_mode: Tuple[int, int],
        wrist_branch: int,
        wrist_singular: bool,
    ) -> None:
        self._robot = robot
        self.joints = joints
        self.platform = platform
        self.working_mode = working_mode
        self.wrist_branch = wrist_branch
        self.wrist_singular = wrist_singular

    @cached_property
    def jacobian(self) -> np.ndarray:
        """(6, 7) Jacobian of the tool twist here (see :meth:`HybridRobot.jacobian`)."""
        return self._robot.jacobian(self.joints, platform=self.platform)

    @cached_property
    def inverse_condition(self) -> float:
        """Singularity measure in [0, 1], 0 at a singularity.

        See :meth:`HybridRobot.inverse_condition`.
        """
        return self._robot.inverse_condition(self.joints, platform=self.platform)

    def __repr__(self) -> str:
        j = ", ".join(f"{v:.6f}" for v in self.joints)
        a, b, h = self.platform
        return (
            f"IKSolution(joints=[{j}], platform=(alpha={a:.6f}, beta={b:.6f}, h={h:.6f}), "
            f"working_mode={self.working_mode})"
        )


class HybridRobot:
    """Kinematics of the 3+4 hybrid robot built from a :class:`RobotDescription`.

    Args:
        description: the robot description.
        drive_counts: True (the default): the joints are limited by the description's
            effective limits (:attr:`~hybrid_description.RobotDescription.joint_limits`, the
            joint limits cut to the drives' count limits), as the robot is commissioned.
            False: by the joint limits alone (the paper's mechanism; the workspace's
            ``strokes`` constraint sets, :meth:`with_limits`).

    Attributes:
        description: the description given.
        geometry: its geometry.
        joint_names: the seven joint names, in joint order.
        joint_limits: (7,) :class:`~hybrid_description.JointLimit` the inverse kinematics
            and every limit check use (see ``drive_counts``).
        drive_counts: as given.
        lower: (7,) lower position limits of ``joint_limits``.
        upper: (7,) upper position limits of ``joint_limits``.
        working_mode: the description's (delta1, delta2).
        exechon: the parallel module.
        characteristic_length: L (m) of the singularity measure.
        T_EW: 4x4 ^E H_W, the wrist output frame W in tool0 (fixed).
        T_WE: 4x4 its inverse, tool0 in W.
        tool_in_wrist: ``T_WE``'s origin and z axis as floats (for the Jacobians).
        home_platform: (alpha, beta, h) of the home pose.
        home_joints: (7,) joints of the home pose.
    """

    def __init__(self, description: RobotDescription, drive_counts: bool = True) -> None:
        self.description = description
        g = description.geometry
        self.geometry = g
        self.joint_names = tuple(description.joint_names)
        self.drive_counts = bool(drive_counts)
        self.joint_limits: Tuple[JointLimit, ...] = (
            description.joint_limits if self.drive_counts else description.mechanism_limits
        )
        self._lower = tuple(lim.lower for lim in self.joint_limits)
        self._upper = tuple(lim.upper for lim in self.joint_limits)
        self.lower = np.array(self._lower, dtype=float)
        self.upper = np.array(self._upper, dtype=float)
        mode = description.working_mode
        self.working_mode: Tuple[int, int] = (int(mode[0]), int(mode[1]))
        self.exechon = ExechonModule(
            g, self.joint_limits[:3], description.passive_limits, self.working_mode
        )
        self.characteristic_length = description.characteristic_length
        # ^E H_W and its inverse (fixed): S sits at (e_x^S, 0, e_z^S) in E, W is rotated by
        # Ry(Theta).
        self._cT, self._sT = math.cos(g.theta_tool), math.sin(g.theta_tool)
        self.T_EW = transform(rot_y(g.theta_tool), (g.e_x_s, 0.0, g.e_z_s))
        self.T_WE = np.linalg.inv(self.T_EW)
        t_WE, z_WE = self.T_WE[:3, 3], self.T_WE[:3, 2]
        self.tool_in_wrist = _jac.ToolInWrist(
            (float(t_WE[0]), float(t_WE[1]), float(t_WE[2])),
            (float(z_WE[0]), float(z_WE[1]), float(z_WE[2])),
        )
        home = description.home
        self.home_platform = PlatformPose(*home.platform)
        legs = self.exechon.leg_lengths(*home.platform)
        self.home_joints = np.array([*legs, *home.wrist, home.tool_roll], dtype=float)
        self._reachability_grids: Dict[Tuple[object, float], object] = {}
        self._other_limits: Optional[HybridRobot] = None

    def with_limits(self, drive_counts: bool) -> "HybridRobot":
        """This robot limited by the effective limits (True) or the joint limits alone (False).

        Itself when it already is; the other one is built once and kept. The workspace's
        constraint sets pick theirs with it (``+counts``: True; the paper's sets: False).
        """
        if bool(drive_counts) == self.drive_counts:
            return self
        if self._other_limits is None:
            self._other_limits = HybridRobot(self.description, drive_counts=not self.drive_counts)
        return self._other_limits

    # ------------------------------------------------------------------ forward
    def _check_joints(self, joints: npt.ArrayLike) -> np.ndarray:
        """The joints as a (7,) float array.

        Raises:
            InvalidJointsError: not 7 values, or a non-finite one (named).
        """
        q = np.asarray(joints, dtype=float)
        if q.shape != (JOINT_COUNT,):
            raise InvalidJointsError(
                f"expected {JOINT_COUNT} joints ({', '.join(JOINT_NAMES)}), got shape {q.shape}"
            )
        if not np.all(np.isfinite(q)):
            bad = [
                f"{JOINT_NAMES[n]}={q[n]}" for n in range(JOINT_COUNT) if not math.isfinite(q[n])
            ]
            raise InvalidJointsError("joint values must be finite: " + ", ".join(bad))
        return q

    def forward_platform(
        self, leg_lengths: FloatVector, seed: Optional[Sequence[float]] = None
    ) -> PlatformPose:
        """(alpha, beta, h) from the leg lengths, in the description's working mode.

        Newton's method starts from ``seed`` (default the home platform). When it lands on an
        assembly of another working mode, every solution is listed and the nearest one in the
        description's working mode is taken.

        Raises:
            InvalidJointsError: a leg length that is not a positive finite number (named).
            ForwardKinematicsError: no assembly of the working mode has these leg lengths.
        """
        seed = tuple(seed) if seed is not None else tuple(self.home_platform)
        try:
            sol = self.exechon.forward(leg_lengths, seed=seed)
            if self.exechon.working_mode_of(*sol) == self.working_mode:
                return sol
        except ForwardKinematicsError:
            pass
        candidates = [
            s
            for s in self.exechon.forward_all(leg_lengths)
            if self.exechon.working_mode_of(*s) == self.working_mode
        ]
        if not candidates:
            q = tuple(float(v) for v in leg_lengths)
            raise ForwardKinematicsError(
                f"no platform pose of working mode {self.working_mode} has leg lengths "
                f"({q[0]:.6f}, {q[1]:.6f}, {q[2]:.6f}) m",
                q,
                math.nan,
                0,
            )
        return min(candidates, key=lambda s: max(abs(a - b) for a, b in zip(s, seed)))

    def frames(
        self, joints: npt.ArrayLike, platform: Optional[Sequence[float]] = None
    ) -> Dict[str, np.ndarray]:
        """4x4 transforms from base_link of the robot's frames.

        Args:
            joints: the seven joints.
            platform: (alpha, beta, h) if known (skips the numerical forward kinematics).

        Returns:
            The frames ``platform``, ``wrist_center``, ``wrist_output`` and ``tool0``.
        """
        q = self._check_joints(joints)
        pose = self._platform_for(q, platform)
        T_OP = self.exechon.platform_frame(*pose)
        T_PS = np.eye(4)
        T_PS[:3, 3] = (self.geometry.h_x, 0.0, self.geometry.h_z)
        T_OS = T_OP @ T_PS
        T_SW = np.eye(4)
        T_SW[:3, :3] = zyz_to_matrix(q[3], q[4], q[5])
        T_OW = T_OS @ T_SW
        T_roll = np.eye(4)
        T_roll[:3, :3] = rot_z(q[6])
        T_OE = T_OW @ self.T_WE @ T_roll
        return {"platform": T_OP, "wrist_center": T_OS, "wrist_output": T_OW, "tool0": T_OE}

    def forward(
        self, joints: npt.ArrayLike, platform_seed: Optional[Sequence[float]] = None
    ) -> np.ndarray:
        """4x4 transform base_link -> tool0 of the seven joints.

        Raises:
            InvalidJointsError: not 7 finite values, or a leg length <= 0.
            ForwardKinematicsError: the leg lengths admit no platform pose (see
                :meth:`forward_platform`).
        """
        q = self._check_joints(joints)
        pose = self.forward_platform(q[:3], seed=platform_seed)
        return self.frames(q, platform=pose)["tool0"]

    def forward_platform_many(
        self, leg_lengths: npt.ArrayLike, guess: Optional[npt.ArrayLike] = None
    ) -> Tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`forward_platform`: (alpha, beta, h) of (N, 3) leg lengths.

        Newton's method on every row at once (:meth:`ExechonModule.forward_batch`), from a
        guess that should be close (a planned path, the previous sample). Unlike
        :meth:`forward_platform` there is no search over every assembly: a row that does not
        converge, or converges to another working mode than the description's, fails.

        Args:
            leg_lengths: (N, 3) (q_A, q_B, q_C) in m.
            guess: (N, 3), or (3,) for every row, starting (alpha, beta, h) (default: the home
                platform for every row).

        Returns:
            platform (N, 3) and converged (N,) bool; failed rows are NaN and False.

        Raises:
            InvalidJointsError: ``leg_lengths`` is not of shape (N, 3).
            ValueError: ``guess`` is neither of shape (N, 3) nor (3,).
        """
        start = np.asarray(self.home_platform if guess is None else guess, dtype=float)
        platform, converged = self.exechon.forward_batch(np.asarray(leg_lengths, float), start)
        converged &= self.exechon.in_working_mode_batch(platform, self.working_mode)
        platform[~converged] = np.nan
        return platform, converged

    def forward_many(
        self, joints: npt.ArrayLike, platform_guess: Optional[npt.ArrayLike] = None
    ) -> np.ndarray:
        """Vectorised :meth:`forward`: (N, 4, 4) transforms base_link -> tool0 of (N, 7) joints.

        Args:
            joints: (N, 7) joints.
            platform_guess: (N, 3) or (3,) guess of (alpha, beta, h) for
                :meth:`forward_platform_many` (default: the home platform).

        Returns:
            (N, 4, 4); rows whose platform does not converge (see
            :meth:`forward_platform_many`) or with non-finite joints are NaN.

        Raises:
            InvalidJointsError: ``joints`` is not of shape (N, 7).
            ValueError: ``platform_guess`` is neither of shape (N, 3) nor (3,).
        """
        q = self._check_joints_many(joints)
        platform, _ = self.forward_platform_many(q[:, :3], platform_guess)
        alpha, beta, h = platform[:, 0], platform[:, 1], platform[:, 2]
        i, j, k = self.exechon.platform_axes_batch(alpha, beta)
        a = -np.cos(alpha) * self.geometry.d_b * np.sin(beta)
        # S = P + h_x i + h_z k with P = a j + h k.
        S = a[:, None] * j + (h + self.geometry.h_z)[:, None] * k + self.geometry.h_x * i
        R_OP = np.stack([i, j, k], axis=2)
        R_OW = R_OP @ _rot_z_many(q[:, 3]) @ _rot_y_many(q[:, 4]) @ _rot_z_many(q[:, 5])
        T = np.zeros((q.shape[0], 4, 4))
        T[:, :3, :3] = R_OW @ self.T_WE[:3, :3] @ _rot_z_many(q[:, 6])
        T[:, :3, 3] = S + R_OW @ self.T_WE[:3, 3]
        T[:, 3, 3] = 1.0
        T[~np.all(np.isfinite(T), axis=(1, 2))] = np.nan
        return T

    def _check_joints_many(self, joints: npt.ArrayLike) -> np.ndarray:
        """The joints as an (N, 7) float array (a row with a non-finite value fails later).

        Raises:
            InvalidJointsError: not of shape (N, 7).
        """
        q = np.asarray(joints, dtype=float)
        if q.ndim != 2 or q.shape[1] != JOINT_COUNT:
            raise InvalidJointsError(
                f"expected (N, {JOINT_COUNT}) joints ({', '.join(JOINT_NAMES)}), "
                f"got shape {q.shape}"
            )
        return q

    @property
    def urdf_joint_names(self) -> Tuple[str, ...]:
        """Every movable joint of hybrid_description's URDF, in chain order.

        The passive joints (:data:`hybrid_description.urdf.PASSIVE_JOINTS`: alpha, beta,
        platform_offset, h), then wrist_1..3 and tool_roll: the keys of
        :meth:`urdf_joint_positions`.
        """
        return (*PASSIVE_JOINTS, *(JOINT_NAMES[n] for n in _SERIAL))

    def urdf_joint_positions(
        self, joints: npt.ArrayLike, platform: Optional[Sequence[float]] = None
    ) -> Dict[str, float]:
        """Values of every movable joint of hybrid_description's URDF for these joints.

        The URDF reaches the platform through passive joints
        (:data:`hybrid_description.urdf.PASSIVE_JOINTS`: alpha, beta, platform_offset, h);
        their values come from the Exechon forward kinematics (skipped when ``platform`` is
        given). Keys in the order of :attr:`urdf_joint_names`.

        Raises:
            InvalidJointsError: not 7 finite values, or a leg length <= 0.
            ForwardKinematicsError: no platform pose has these leg lengths.
        """
        q = self._check_joints(joints)
        alpha, beta, h = self._platform_for(q, platform)
        offset = -math.cos(alpha) * self.geometry.d_b * math.sin(beta)
        out = dict(zip(PASSIVE_JOINTS, (alpha, beta, offset, h)))
        out.update({JOINT_NAMES[n]: float(q[n]) for n in _SERIAL})
        return out

    # ------------------------------------------------------------------ limits
    def _serial_violations(self, values: Sequence[float]) -> List[LimitViolation]:
        """The violated limits of the serial joints, given as (wrist_1..3, tool_roll)."""
        found = [check_joint(self.joint_limits[n], value) for n, value in zip(_SERIAL, values)]
        return [v for v in found if v is not None]

    def check_limits(
        self, joints: npt.ArrayLike, platform: Optional[Sequence[float]] = None
    ) -> List[LimitViolation]:
        """Every violated limit of a joint vector.

        Returns:
            The violations in the order strokes, passive joints, platform height, wrist,
            tool_roll; empty when every limit holds.
        """
        q = self._check_joints(joints)
        pose = tuple(platform) if platform is not None else tuple(self.forward_platform(q[:3]))
        return self.exechon.check_limits(pose, q[:3]) + self._serial_violations(q[3:].tolist())

    # ------------------------------------------------------------------ inverse
    def _resolve_mode(self, working_mode: Optional[Tuple[int, int]]) -> Tuple[int, int]:
        """The working mode to use (default: the description's).

        Raises:
            ValueError: not one of :data:`WORKING_MODES`.
        """
        if working_mode is None:
            return self.working_mode
        mode = (int(working_mode[0]), int(working_mode[1]))
        if mode not in WORKING_MODES:
            raise ValueError(
                f"working_mode must be one of {WORKING_MODES} (delta1, delta2), got {working_mode}"
            )
        return mode

    def _resolve_seed(self, seed: Optional[npt.ArrayLike]) -> Tuple[float, ...]:
        """The seed joints as floats (default: the home joints)."""
        if seed is None:
            return tuple(self.home_joints.tolist())
        return tuple(self._check_joints(seed).tolist())

    def inverse(
        self,
        T: npt.ArrayLike,
        tool_roll: Optional[float] = 0.0,
        seed: Optional[npt.ArrayLike] = None,
        working_mode: Optional[Tuple[int, int]] = None,
    ) -> IKSolution:
        """Joints that put tool0 at the pose ``T`` (4x4, base_link).

        Args:
            T: desired base_link -> tool0 transform.
            tool_roll: the redundant joint (rad), or None to let the solver choose it: the value
                inside the tool_roll limits that maximises the smallest normalised distance of
                the other six joints to their limits,
                ``min_n min(q_n - lo_n, hi_n - q_n) / (hi_n - lo_n)``.
            seed: current joints; the wrist branch nearest them is taken (default: home joints).
            working_mode: (delta1, delta2) of the Exechon module (default: the description's).

        Raises:
            InvalidPoseError: ``T`` is not a finite rigid transform.
            InvalidJointsError: ``seed`` is not 7 finite values, or ``tool_roll`` is not finite.
            ValueError: ``working_mode`` is not one of :data:`WORKING_MODES`.
            UnreachableError: outside the workspace, or a limit is violated; the message names
                each violated limit with its value.
        """
        rows = check_rigid_transform(T)
        mode = self._resolve_mode(working_mode)
        current = self._resolve_seed(seed)
        if tool_roll is None:
            return self._inverse_choose_roll(np.asarray(T, dtype=float), current, mode)
        tool_roll = float(tool_roll)
        if not math.isfinite(tool_roll):
            raise InvalidJointsError(f"tool_roll must be finite, got {tool_roll}")
        sol, violations = self._solve(rows, tool_roll, current, mode)
        if violations:
            raise UnreachableError("pose outside the robot's limits", violations)
        return sol

    def _solve(
        self,
        rows: List[List[float]],
        tool_roll: float,
        current: Sequence[float],
        mode: Tuple[int, int],
    ) -> Tuple[IKSolution, List[LimitViolation]]:
        """Solve one validated pose; return the solution and its limit violations."""
        g = self.geometry
        c4, s4 = math.cos(tool_roll), math.sin(tool_roll)
        # M = R_OE Rz(-th4): columns m0, m1, m2.
        e0 = (rows[0][0], rows[1][0], rows[2][0])
        e1 = (rows[0][1], rows[1][1], rows[2][1])
        e2 = (rows[0][2], rows[1][2], rows[2][2])
        m0 = (c4 * e0[0] - s4 * e1[0], c4 * e0[1] - s4 * e1[1], c4 * e0[2] - s4 * e1[2])
        m1 = (s4 * e0[0] + c4 * e1[0], s4 * e0[1] + c4 * e1[1], s4 * e0[2] + c4 * e1[2])
        m2 = e2
        cT, sT = self._cT, self._sT
        # R_OW = M Ry(Theta), S = p_E + M (e_x^S, 0, e_z^S).
        w0 = (cT * m0[0] - sT * m2[0], cT * m0[1] - sT * m2[1], cT * m0[2] - sT * m2[2])
        w1 = m1
        w2 = (sT * m0[0] + cT * m2[0], sT * m0[1] + cT * m2[1], sT * m0[2] + cT * m2[2])
        S = (
            rows[0][3] + g.e_x_s * m0[0] + g.e_z_s * m2[0],
            rows[1][3] + g.e_x_s * m0[1] + g.e_z_s * m2[1],
            rows[2][3] + g.e_x_s * m0[2] + g.e_z_s * m2[2],
        )
        platform = self.exechon.inverse(S, mode)
        i, j, k = self.exechon.platform_axes(platform.alpha, platform.beta)

        def dot(a: Sequence[float], b: Sequence[float]) -> float:
            return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

        R_PW = (
            (dot(i, w0), dot(i, w1), dot(i, w2)),
            (dot(j, w0), dot(j, w1), dot(j, w2)),
            (dot(k, w0), dot(k, w1), dot(k, w2)),
        )
        wrist = solve_wrist(R_PW, current[3:6], self._lower[3:6], self._upper[3:6])
        legs = self.exechon.leg_lengths(*platform)
        joints = np.array(
            [legs[0], legs[1], legs[2], wrist.theta1, wrist.theta2, wrist.theta3, tool_roll]
        )
        serial = (wrist.theta1, wrist.theta2, wrist.theta3, tool_roll)
        violations = self.exechon.check_limits(platform, legs) + self._serial_violations(serial)
        sol = IKSolution(self, joints, platform, mode, wrist.branch, wrist.singular)
        return sol, violations

    def _margin(self, joints: np.ndarray) -> np.ndarray:
        """Smallest normalised distance of joints 0..5 to their limits, per row.

        Negative when a joint is outside its limits.
        """
        lo, hi = self.lower[:6], self.upper[:6]
        q = joints[..., :6]
        return np.min(np.minimum(q - lo, hi - q) / (hi - lo), axis=-1)

    def _inverse_choose_roll(
        self, T: np.ndarray, current: Sequence[float], mode: Tuple[int, int]
    ) -> IKSolution:
        """:meth:`inverse` with ``tool_roll=None``: sample the tool_roll range, then refine."""
        lo, hi = self._lower[6], self._upper[6]
        rolls = np.linspace(lo, hi, TOOL_ROLL_SAMPLES)
        Ts = np.broadcast_to(T, (len(rolls), 4, 4))
        joints, ok = self.inverse_many(Ts, rolls, seed=current, working_mode=mode)
        if not np.any(ok):
            # Report the limits at the tool_roll that comes closest.
            scores = np.where(
                np.isfinite(joints[:, 0]), self._margin(np.nan_to_num(joints, nan=0.0)), -np.inf
            )
            best = float(rolls[int(np.argmax(scores))])
            try:
                _, violations = self._solve(check_rigid_transform(T), best, current, mode)
            except UnreachableError as exc:
                raise UnreachableError(
                    f"no tool_roll in [{lo:.3f}, {hi:.3f}] rad reaches the pose: {exc.reason}"
                ) from None
            raise UnreachableError(
                f"no tool_roll in [{lo:.3f}, {hi:.3f}] rad reaches the pose within limits; "
                f"nearest at tool_roll {best:.3f} rad",
                violations,
            )
        scores = np.where(ok, self._margin(joints), -np.inf)
        n = int(np.argmax(scores))
        rows = check_rigid_transform(T)
        step = rolls[1] - rolls[0]

        def score(roll: float) -> float:
            try:
                sol, violations = self._solve(rows, roll, current, mode)
            except UnreachableError:
                return -math.inf
            return -math.inf if violations else float(self._margin(sol.joints))

        # Golden-section refinement around the best sample.
        a, b = max(lo, rolls[n] - step), min(hi, rolls[n] + step)
        gr = (math.sqrt(5.0) - 1.0) / 2.0
        x1, x2 = b - gr * (b - a), a + gr * (b - a)
        f1, f2 = score(x1), score(x2)
        for _ in range(30):
            if f1 >= f2:
                b, x2, f2 = x2, x1, f1
                x1 = b - gr * (b - a)
                f1 = score(x1)
            else:
                a, x1, f1 = x1, x2, f2
                x2 = a + gr * (b - a)
                f2 = score(x2)
        best_roll, best_score = (x1, f1) if f1 >= f2 else (x2, f2)
        if best_score < scores[n]:
            best_roll = float(rolls[n])
        sol, violations = self._solve(rows, best_roll, current, mode)
        if violations:  # cannot happen for a sample that passed, kept as a guard
            raise UnreachableError("pose outside the robot's limits", violations)
        return sol

    def inverse_many(
        self,
        Ts: np.ndarray,
        tool_rolls: Union[np.ndarray, Sequence[float], float],
        seed: Optional[npt.ArrayLike] = None,
        working_mode: Optional[Tuple[int, int]] = None,
    ) -> Tuple[np.ndarray, np.ndarray]:
        """Vectorised inverse kinematics.

        Args:
            Ts: (N, 4, 4) poses of tool0 in base_link.
            tool_rolls: (N,) tool_roll values (or one value for all).
            seed: (7,) or (N, 7) current joints for the wrist branch choice (default: home).
            working_mode: (delta1, delta2) (default: the description's).

        Returns:
            joints (N, 7) and ok (N,) bool: ok is False where the pose is invalid, unreachable
            or violates a limit (joints there may be NaN or outside limits). See
            :meth:`inverse_many_detailed` for the platform poses as well.
        """
        joints, ok, _ = self.inverse_many_detailed(Ts, tool_rolls, seed, working_mode)
        return joints, ok

    def inverse_many_detailed(
        self,
        Ts: np.ndarray,
        tool_rolls: Union[np.ndarray, Sequence[float], float],
        seed: Optional[npt.ArrayLike] = None,
        working_mode: Optional[Tuple[int, int]] = None,
    ) -> BatchIK:
        """Vectorised inverse kinematics, with the platform pose of every row.

        Args:
            Ts: (N, 4, 4) poses of tool0 in base_link.
            tool_rolls: (N,) tool_roll values (or one value for all).
            seed: (7,) or (N, 7) current joints for the wrist branch choice (default: home).
            working_mode: (delta1, delta2) (default: the description's).

        Returns:
            :class:`BatchIK` (joints (N, 7), ok (N,), platform (N, 3)): ok is False where the
            pose is invalid, unreachable or violates a limit (joints there may be NaN or
            outside limits); the platform poses feed :meth:`jacobian_many` and the other batch
            velocity methods without a forward kinematics.

        Raises:
            InvalidPoseError: ``Ts`` is not of shape (N, 4, 4).
            ValueError: ``working_mode`` is not one of :data:`WORKING_MODES`.
        """
        Ts = np.asarray(Ts, dtype=float)
        if Ts.ndim != 3 or Ts.shape[1:] != (4, 4):
            raise InvalidPoseError(f"Ts must have shape (N, 4, 4), got {Ts.shape}")
        N = Ts.shape[0]
        rolls = np.broadcast_to(np.asarray(tool_rolls, dtype=float), (N,))
        mode = self._resolve_mode(working_mode)
        if seed is None:
            current = np.broadcast_to(self.home_joints, (N, JOINT_COUNT))
        else:
            current = np.broadcast_to(np.asarray(seed, dtype=float), (N, JOINT_COUNT))
        if N <= _INVERSE_BLOCK:
            return _inverse_many_components(self, Ts, rolls, current, mode)
        # Blocks of rows small enough for their temporaries to stay in the CPU caches; the
        # rows are independent, so the answers are those of one call.
        joints = np.empty((N, JOINT_COUNT))
        ok = np.empty(N, dtype=bool)
        platform = np.empty((N, 3))
        for start in range(0, N, _INVERSE_BLOCK):
            rows = slice(start, min(N, start + _INVERSE_BLOCK))
            part = _inverse_many_components(self, Ts[rows], rolls[rows], current[rows], mode)
            joints[rows], ok[rows], platform[rows] = part
        return BatchIK(joints, ok, platform)

    # ------------------------------------------------------------------ workspace
    def reachable(
        self,
        points: npt.ArrayLike,
        point: str = "S",
        constraints: str = "strokes+passive",
        tool_rotation: Optional[npt.ArrayLike] = None,
        tool_roll: float = 0.0,
        fast: bool = False,
        resolution: float = 0.002,
    ) -> np.ndarray:
        """Which points are inside the reachable set (vectorised membership).

        Args:
            points: (N, 3) (or one (3,)) positions in base_link, m.
            point: ``"P"`` (platform origin), ``"S"`` (wrist centre) or ``"tool0"``.
            constraints: ``"strokes"``, ``"strokes+passive"`` or ``"strokes+passive+box"``
                (the paper's mechanism, joint limits alone), or one of them with
                ``"+counts"`` (the strokes and wrist cut to the drives' count limits, what
                :meth:`inverse` allows); see :mod:`hybrid_kinematics.workspace_limits`.
            tool_rotation: for tool0, the 3x3 tool orientation in base_link (default: the
                home pose's).
            tool_roll: for tool0, the tool_roll (rad).
            fast: answer from a lattice of exact answers built once per set and resolution
                and kept by this robot (:class:`~hybrid_kinematics.workspace.ReachabilityGrid`):
                exact for every point farther than (sqrt(3)/2) ``resolution`` from the
                boundary. Otherwise exact everywhere, through the inverse kinematics and every
                limit check.
            resolution: the lattice step of ``fast`` (m).

        Returns:
            (N,) bool.

        Raises:
            ValueError: unknown point or constraint set, points not (N, 3), a bad
                tool_rotation or resolution.
        """
        from .workspace import ReachabilityGrid, reachable, spec_for

        spec = spec_for(point, constraints, tool_rotation, tool_roll)
        if not fast:
            return reachable(self, points, spec)
        key = (spec, float(resolution))
        grid = self._reachability_grids.get(key)
        if not isinstance(grid, ReachabilityGrid):
            grid = ReachabilityGrid.build(self, spec, resolution)
            self._reachability_grids[key] = grid
        return grid.contains(points)

    # ------------------------------------------------------------------ velocities
    def _platform_for(
        self, joints: np.ndarray, platform: Optional[Sequence[float]]
    ) -> PlatformPose:
        """``platform`` if given, else the platform of the legs of ``joints``."""
        return (
            PlatformPose(*platform) if platform is not None else self.forward_platform(joints[:3])
        )

    def jacobian(
        self, joints: npt.ArrayLike, platform: Optional[Sequence[float]] = None
    ) -> np.ndarray:
        """(6, 7) Jacobian: tool twist per joint rate.

        The twist is the linear velocity of tool0 and the angular velocity, in base_link.
        Exact (analytic): J = J_x . blockdiag(dq/dx^-1, I4) with J_x the twist per
        platform-parameter and wrist rate and dq/dx the leg-length Jacobian of the Exechon
        module.

        Raises:
            SingularityError: at a parallel singularity (dq/dx not invertible).
        """
        q = self._check_joints(joints)
        pose = self._platform_for(q, platform)
        return _jac.tool_jacobian(self.exechon, self.tool_in_wrist, q, pose)

    def joint_rates(
        self,
        joints: npt.ArrayLike,
        twist: Sequence[float],
        tool_roll_rate: float = 0.0,
        platform: Optional[Sequence[float]] = None,
    ) -> np.ndarray:
        """Joint rates (7,) that produce a tool twist at a given tool_roll rate.

        Args:
            joints: the seven joints.
            twist: (vx, vy, vz, wx, wy, wz) of tool0 in base_link.
            tool_roll_rate: the rate of the redundant joint (rad/s).
            platform: (alpha, beta, h) if known.

        Raises:
            ValueError: ``twist`` is not 6 finite values.
            SingularityError: the six non-redundant joints cannot produce every twist here.
        """
        q = self._check_joints(joints)
        return _jac.joint_rates(
            self.exechon,
            self.tool_in_wrist,
            q,
            self._platform_for(q, platform),
            np.asarray(twist, dtype=float),
            float(tool_roll_rate),
        )

    def inverse_condition(
        self, joints: npt.ArrayLike, platform: Optional[Sequence[float]] = None
    ) -> float:
        """Inverse condition number (sigma_min / sigma_max) of the six non-redundant joints.

        Of their 6x6 Jacobian: the linear rows are divided by the description's characteristic
        length L and the leg columns multiplied by it, so every entry is dimensionless. 0 means
        singular (parallel, wrist or combined), 1 isotropic.
        """
        q = self._check_joints(joints)
        pose = self._platform_for(q, platform)
        return _jac.inverse_condition(
            self.exechon, self.tool_in_wrist, self.characteristic_length, q, pose
        )

    # ------------------------------------------------------------------ velocities, batch
    def _platforms_many(
        self, joints: np.ndarray, platforms: Optional[npt.ArrayLike]
    ) -> np.ndarray:
        """``platforms`` as (N, 3) if given, else the platforms of the legs of ``joints``.

        Raises:
            ValueError: ``platforms`` is not of shape (N, 3).
        """
        if platforms is None:
            return self.forward_platform_many(joints[:, :3])[0]
        out = np.asarray(platforms, dtype=float)
        if out.shape != (joints.shape[0], 3):
            raise ValueError(
                f"platforms must have shape ({joints.shape[0]}, 3) (alpha, beta, h), "
                f"got {out.shape}"
            )
        return out

    def jacobian_many(
        self, joints: npt.ArrayLike, platforms: Optional[npt.ArrayLike] = None
    ) -> np.ndarray:
        """Vectorised :meth:`jacobian`: (N, 6, 7) tool twist per joint rate.

        Args:
            joints: (N, 7) joints.
            platforms: (N, 3) (alpha, beta, h) if known (e.g. from
                :meth:`inverse_many_detailed`); else :meth:`forward_platform_many` from the
                legs, guessed at home.

        Returns:
            (N, 6, 7); rows at a parallel singularity, without a platform or with non-finite
            joints are NaN.

        Raises:
            InvalidJointsError: ``joints`` is not of shape (N, 7).
            ValueError: ``platforms`` is not of shape (N, 3).
        """
        q = self._check_joints_many(joints)
        P = self._platforms_many(q, platforms)
        return _jac.tool_jacobian_batch(self.exechon, self.tool_in_wrist, q, P)

    def joint_rates_many(
        self,
        joints: npt.ArrayLike,
        twists: npt.ArrayLike,
        tool_roll_rates: Union[npt.ArrayLike, float] = 0.0,
        platforms: Optional[npt.ArrayLike] = None,
    ) -> np.ndarray:
        """Vectorised :meth:`joint_rates`: (N, 7) joint rates producing (N, 6) tool twists.

        Args:
            joints: (N, 7) joints.
            twists: (N, 6) (vx, vy, vz, wx, wy, wz) of tool0 in base_link.
            tool_roll_rates: (N,) rates of the redundant joint (rad/s), or one for every row.
            platforms: (N, 3) (alpha, beta, h) if known (see :meth:`jacobian_many`).

        Returns:
            (N, 7); rows where the six non-redundant joints cannot produce every twist, without
            a platform or with non-finite inputs are NaN.

        Raises:
            InvalidJointsError: ``joints`` is not of shape (N, 7).
            ValueError: ``twists`` is not (N, 6), ``tool_roll_rates`` neither (N,) nor one
                value, or ``platforms`` not (N, 3).
        """
        q = self._check_joints_many(joints)
        P = self._platforms_many(q, platforms)
        return _jac.joint_rates_batch(
            self.exechon,
            self.tool_in_wrist,
            q,
            P,
            np.asarray(twists, dtype=float),
            np.asarray(tool_roll_rates, dtype=float),
        )

    def inverse_condition_many(
        self, joints: npt.ArrayLike, platforms: Optional[npt.ArrayLike] = None
    ) -> np.ndarray:
        """Vectorised :meth:`inverse_condition`: (N,) values in [0, 1].

        Args:
            joints: (N, 7) joints.
            platforms: (N, 3) (alpha, beta, h) if known (see :meth:`jacobian_many`).

        Returns:
            (N,); 0 at a singularity, and for rows without a platform or with non-finite
            joints.

        Raises:
            InvalidJointsError: ``joints`` is not of shape (N, 7).
            ValueError: ``platforms`` is not of shape (N, 3).
        """
        q = self._check_joints_many(joints)
        P = self._platforms_many(q, platforms)
        return _jac.inverse_condition_batch(
            self.exechon, self.tool_in_wrist, self.characteristic_length, q, P
        )


def _rot_y_many(angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about y (vectorised :func:`~hybrid_kinematics.rotations.rot_y`)."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((angles.shape[0], 3, 3))
    out[:, 0, 0], out[:, 0, 2], out[:, 1, 1], out[:, 2, 0], out[:, 2, 2] = c, s, 1.0, -s, c
    return out


def _rot_z_many(angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about z (vectorised :func:`~hybrid_kinematics.rotations.rot_z`)."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((angles.shape[0], 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
    return out


def _inverse_many_components(
    robot: HybridRobot,
    Ts: np.ndarray,
    rolls: np.ndarray,
    current: np.ndarray,
    mode: Tuple[int, int],
) -> BatchIK:
    """:meth:`HybridRobot.inverse_many_detailed` on (N,) component arrays (rows last).

    The same steps and formulas as :meth:`HybridRobot.inverse` (Algorithm 1), written per
    matrix entry: the pose check of :func:`~hybrid_kinematics.rotations.rigid_transform_mask`,
    the wrist centre, the closed-form platform, only the five entries of R_PW the ZYZ
    branches need (no (N, 3, 3) products), the
    branch choice of :func:`~hybrid_kinematics.wrist.solve_wrist_batch` and the limit checks
    of :meth:`ExechonModule.within_limits_batch`. Every row agrees with the scalar
    :meth:`HybridRobot.inverse` to rounding (tests: 1e-12).
    """
    g = robot.geometry
    ex = robot.exechon
    N = Ts.shape[0]
    tol = LIMIT_TOLERANCE
    # The 16 entries, each a contiguous (N,) array.
    T = np.ascontiguousarray(Ts.reshape(N, 16).T)
    (r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz, b0, b1, b2, b3) = T
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(T).all(axis=0) & np.isfinite(rolls)
        orth = np.abs(r00 * r00 + r10 * r10 + r20 * r20 - 1.0)
        orth = np.maximum(orth, np.abs(r01 * r01 + r11 * r11 + r21 * r21 - 1.0))
        orth = np.maximum(orth, np.abs(r02 * r02 + r12 * r12 + r22 * r22 - 1.0))
        orth = np.maximum(orth, np.abs(r00 * r01 + r10 * r11 + r20 * r21))
        orth = np.maximum(orth, np.abs(r00 * r02 + r10 * r12 + r20 * r22))
        orth = np.maximum(orth, np.abs(r01 * r02 + r11 * r12 + r21 * r22))
        det = (
            r00 * (r11 * r22 - r12 * r21)
            - r01 * (r10 * r22 - r12 * r20)
            + r02 * (r10 * r21 - r11 * r20)
        )
        valid_pose = (
            finite
            & (orth <= ROTATION_TOLERANCE)
            & (det > 0.0)
            & (b0 == 0.0)
            & (b1 == 0.0)
            & (b2 == 0.0)
            & (b3 == 1.0)
        )
    c4, s4 = np.cos(rolls), np.sin(rolls)
    # M = R_OE Rz(-th4): columns m0, m1, m2 = e2; R_OW = M Ry(Theta) = (w0, m1, w2).
    m0 = (c4 * r00 - s4 * r01, c4 * r10 - s4 * r11, c4 * r20 - s4 * r21)
    m1 = (s4 * r00 + c4 * r01, s4 * r10 + c4 * r11, s4 * r20 + c4 * r21)
    m2 = (r02, r12, r22)
    cT, sT = robot._cT, robot._sT
    w0 = tuple(cT * m0[n] - sT * m2[n] for n in range(3))
    w2 = tuple(sT * m0[n] + cT * m2[n] for n in range(3))
    S = tuple(p + g.e_x_s * m0[n] + g.e_z_s * m2[n] for n, p in enumerate((px, py, pz)))
    sa, ca, sb, cb, h, reach = ex.inverse_terms(S[0], S[1], S[2], ex.h_x, ex.h_z, mode)
    solved = valid_pose & reach
    alpha = np.where(solved, np.arctan2(sa, ca), 0.0)
    beta = np.where(solved, np.arctan2(sb, cb), 0.0)
    h = np.where(solved, h, 0.0)
    # The sines and cosines of the angles, as the scalar inverse uses them (near a singular
    # wrist, theta1 and theta3 amplify a last-bit difference in the platform axes).
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    # Platform axes i = (sa, 0, ca), j = (-sb ca, cb, sb sa), k = (-cb ca, -sb, cb sa);
    # R_PW[a][b] = axis_a . w_b.
    jx, jz = -sb * ca, sb * sa
    kx, kz = -cb * ca, cb * sa
    r13 = sa * w2[0] + ca * w2[2]
    r23 = jx * w2[0] + cb * w2[1] + jz * w2[2]
    r33 = kx * w2[0] - sb * w2[1] + kz * w2[2]
    r31 = kx * w0[0] - sb * w0[1] + kz * w0[2]
    r32 = kx * m1[0] - sb * m1[1] + kz * m1[2]
    lo_w, hi_w = robot._lower[3:6], robot._upper[3:6]
    wrist, singular = _wrist_components(r13, r23, r33, r31, r32, current, lo_w, hi_w)
    if np.any(singular):
        r11 = sa * w0[0] + ca * w0[2]
        r21 = jx * w0[0] + cb * w0[1] + jz * w0[2]
        for row in np.flatnonzero(singular):
            R = [
                [float(r11[row]), 0.0, float(r13[row])],
                [float(r21[row]), 0.0, float(r23[row])],
                [float(r31[row]), float(r32[row]), float(r33[row])],
            ]
            sol = zyz_branches(R, current[row, 3:6].tolist(), lo_w, hi_w)[0]
            wrist[0][row], wrist[1][row], wrist[2][row] = sol[0], sol[1], sol[2]
    # Leg lengths (Eq. 7-8, corrected), as ExechonModule.leg_lengths_batch.
    t1 = g.d_b * sa - g.p_b
    t2 = g.d_b * ca * cb + h
    t3 = g.d_b * ca - t2 * cb
    # sqrt(u^2 + w^2) as the scalar ExechonModule.leg_lengths computes it (np.hypot is ~20x
    # slower and differs from it in the last bit).
    u_a, w_a = t3 - g.p_a * sb - g.h_a * cb, t2 * sb - g.p_a * cb + g.h_a * sb + g.d_a
    u_c, w_c = t3 - g.p_c * sb - g.h_c * cb, t2 * sb - g.p_c * cb + g.h_c * sb + g.d_c
    q_b = np.sqrt(t1 * t1 + t2 * t2)
    q_a = np.sqrt(u_a * u_a + w_a * w_a)
    q_c = np.sqrt(u_c * u_c + w_c * w_c)
    joints = np.empty((N, JOINT_COUNT))
    for n, column in enumerate((q_a, q_b, q_c, wrist[0], wrist[1], wrist[2], rolls)):
        joints[:, n] = column
    # Limits: serial joints, strokes, passive angles, platform height
    # (as ExechonModule.within_limits_batch).
    ok = solved.copy()
    for n, value in enumerate((wrist[0], wrist[1], wrist[2], rolls), start=3):
        ok &= (value >= robot.lower[n] - tol) & (value <= robot.upper[n] + tol)
    for n, q in enumerate((q_a, q_b, q_c)):
        ok &= (q >= ex.stroke_lower[n] - tol) & (q <= ex.stroke_upper[n] + tol)
    a = -ca * ex.d[1] * sb
    P = (a * jx + h * kx, a * cb - h * sb, a * jz + h * kz)
    pa, pb, pc = ex.p
    legs = (
        (P[0] + pa * jx, P[1] + pa * cb - ex.d[0], P[2] + pa * jz),
        (P[0] + pb * sa - ex.d[1], P[1], P[2] + pb * ca),
        (P[0] + pc * jx, P[1] + pc * cb - ex.d[2], P[2] + pc * jz),
    )
    pl = ex.passive
    ac = (pl.leg_ac_gamma_x, pl.leg_ac_gamma_y)
    for v, (lim_x, lim_y) in zip(legs, (ac, (pl.leg_b_gamma_x, pl.leg_b_gamma_y), ac)):
        gx = np.arctan2(v[0], v[2])
        gy = np.arctan2(v[1], v[2])
        ok &= (gx >= lim_x[0] - tol) & (gx <= lim_x[1] + tol)
        ok &= (gy >= lim_y[0] - tol) & (gy <= lim_y[1] + tol)
    ok &= P[2] >= pl.platform_min_z - tol
    platform = np.empty((N, 3))
    platform[:, 0] = alpha
    platform[:, 1] = beta
    platform[:, 2] = h
    joints[~solved] = np.nan
    platform[~solved] = np.nan
    return BatchIK(joints, ok, platform)


def _wrist_components(
    r13: np.ndarray,
    r23: np.ndarray,
    r33: np.ndarray,
    r31: np.ndarray,
    r32: np.ndarray,
    current: np.ndarray,
    lower: Sequence[float],
    upper: Sequence[float],
) -> Tuple[List[np.ndarray], np.ndarray]:
    """:func:`~hybrid_kinematics.wrist.solve_wrist_batch` on the five entries of R_PW it uses.

    Returns:
        [theta1, theta2, theta3] (each (N,)) and singular (N,) bool; singular rows still need
        :func:`~hybrid_kinematics.wrist.zyz_branches`.
    """
    tol = LIMIT_TOLERANCE
    s = np.sqrt(np.clip(1.0 - r33 * r33, 0.0, None))
    c = [current[:, 3 + n] for n in range(3)]  # views: a broadcast seed stays 0-stride
    branches = []
    for sign in (1.0, -1.0):
        t1 = _representative_components(
            np.arctan2(sign * r23, sign * r13), c[0], lower[0], upper[0]
        )
        t2 = np.arctan2(sign * s, r33)
        t3 = _representative_components(
            np.arctan2(sign * r32, -sign * r31), c[2], lower[2], upper[2]
        )
        inside = (t1 >= lower[0] - tol) & (t1 <= upper[0] + tol)
        inside &= (t2 >= lower[1] - tol) & (t2 <= upper[1] + tol)
        inside &= (t3 >= lower[2] - tol) & (t3 <= upper[2] + tol)
        change = np.maximum(np.maximum(np.abs(t1 - c[0]), np.abs(t2 - c[1])), np.abs(t3 - c[2]))
        branches.append((t1, t2, t3, inside, change))
    b1, b2 = branches
    pick2 = (b2[3] & ~b1[3]) | ((b1[3] == b2[3]) & (b2[4] < b1[4]))
    out = [np.where(pick2, b2[n], b1[n]) for n in range(3)]
    return out, s < SINGULAR_TOLERANCE


def _representative_components(
    angle: np.ndarray, reference: np.ndarray, lower: float, upper: float
) -> np.ndarray:
    """:func:`~hybrid_kinematics.wrist._representative_batch` without the (N, 3) stack.

    The candidate base, base - 2 pi, base + 2 pi nearest the reference, those inside
    [lower, upper] first; ties go to the earlier candidate, as ``argmin`` does.
    """
    two_pi = 2.0 * math.pi
    base = angle + two_pi * np.round((reference - angle) / two_pi)
    lo, hi = lower - LIMIT_TOLERANCE, upper + LIMIT_TOLERANCE
    best = base.copy()
    # The distance to the reference, plus 1e6 outside the limits (a boolean times 1e6).
    best_d = np.abs(base - reference) + ((base < lo) | (base > hi)) * 1e6
    for cand in (base - two_pi, base + two_pi):
        d = np.abs(cand - reference) + ((cand < lo) | (cand > hi)) * 1e6
        better = d < best_d
        if np.any(better):
            np.copyto(best, cand, where=better)
            np.copyto(best_d, d, where=better)
    return best
