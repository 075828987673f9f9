"""The exceptions of hybrid_trajectory, all :class:`TrajectoryError`.

* :class:`PlanningError` (a :class:`ValueError`: a bad request is a bad value): every
  infeasible planning request. Each subclass is one kind of failure, and the attributes say
  where: the first failing time on the path, the joint (or limit) concerned, the limit and the
  value reached, so that a node can answer with a specific code and a user can fix the request.
* :class:`GoalError` (a :class:`ValueError`): a trajectory_server goal or request that cannot be
  executed, with its result code (:class:`~hybrid_trajectory.server_goals.ErrorCode`).
* The internal control flow of the planner (``_Stretch``) and of the server (``_Stop`` and its
  kinds, ``_Refused``): private, never out of the package, and not ValueErrors (no
  ``except ValueError`` on their way can take them for a bad value).
"""

from __future__ import annotations

import math
from typing import Optional

__all__ = [
    "TrajectoryError",
    "PlanningError",
    "InvalidRequestError",
    "UnreachablePathError",
    "LimitExceededError",
    "SingularPathError",
    "BranchJumpError",
    "GoalError",
]


class TrajectoryError(Exception):
    """Base of every exception of hybrid_trajectory."""


class PlanningError(TrajectoryError, ValueError):
    """A motion that cannot be planned (or would violate a limit if executed).

    Args:
        reason: what is wrong, in words.
        time: the first failing time on the path (s from the start), if the failure is on it.
        joint: the joint or limit concerned (e.g. ``"leg_b"``, ``"leg_a gamma_x"``), if any.
        limit: the limit that fails (e.g. ``"velocity"``, ``"stroke"``, ``"inverse condition"``).
        value: the value reached there (SI units), if any.
        bound: the bound it passes, if any.
        source: where a position bound comes from (``"joint limit"``,
            ``"drive counts: -350000 qc"``: the robot description's effective limits), if any.
        detail: the violation in the robot description's words (e.g. ``"leg_a = 0.346 m
            above its upper limit 0.339222 m (drive counts: -350000 qc)"``); when given, the
            message is ``<reason> (at t = ... s): <detail>``.
    """

    def __init__(
        self,
        reason: str,
        *,
        time: Optional[float] = None,
        joint: str = "",
        limit: str = "",
        value: Optional[float] = None,
        bound: Optional[float] = None,
        source: str = "",
        detail: str = "",
    ) -> None:
        self.reason = reason
        self.time = time
        self.joint = joint
        self.limit = limit
        self.value = value
        self.bound = bound
        self.source = source
        self.detail = detail
        super().__init__(self._message())

    def _message(self) -> str:
        if self.detail:
            when = ""
            if self.time is not None and math.isfinite(self.time):
                when = f" (at t = {self.time:.3f} s)"
            return f"{self.reason}{when}: {self.detail}"
        where = []
        if self.time is not None and math.isfinite(self.time):
            where.append(f"at t = {self.time:.3f} s")
        if self.joint:
            where.append(self.joint)
        if self.limit:
            where.append(self.limit)
        if self.value is not None:
            text = f"value {self.value:.6g}"
            if self.bound is not None:
                text += f" beyond {self.bound:.6g}"
            where.append(text)
        return f"{self.reason} ({', '.join(where)})" if where else self.reason


class InvalidRequestError(PlanningError):
    """The request itself is malformed.

    A non-finite or non-rigid pose, a scaling outside (0, 1], a period outside 1..255 ms, an
    unknown time law or joint name, a bad shape.
    """


class UnreachablePathError(PlanningError):
    """A pose on the path has no inverse kinematics solution inside the limits."""


class LimitExceededError(PlanningError):
    """A joint position, velocity or acceleration limit would be exceeded on the path."""


class SingularPathError(PlanningError):
    """The path comes closer to a singularity than the inverse condition threshold allows."""


class BranchJumpError(PlanningError):
    """The wrist changes its inverse kinematics branch between two samples (a jump)."""


class GoalError(TrajectoryError, ValueError):
    """A goal (or request) that cannot be executed, with the result code that says why.

    Args:
        code: the result's error code (a :class:`~hybrid_trajectory.server_goals.ErrorCode`;
            typed ``int`` here, which it is, so that this module imports no other).
        message: the reason, naming the field and the value.

    Attributes:
        code: as given.
        message: as given.
    """

    def __init__(self, code: int, message: str) -> None:
        self.code = code
        self.message = message
        super().__init__(message)


class _Stretch(TrajectoryError):
    """The drives' cubics between the knots accelerate ``ratio`` times the scaled limit.

    Raised by the planner's last step, caught by the planner, which slows the motion down.
    """

    def __init__(self, ratio: float) -> None:
        super().__init__(ratio)
        self.ratio = ratio


class _Stop(TrajectoryError):
    """A server goal stops before its motion ends (internal control flow)."""


class _Canceled(_Stop):
    """The client canceled the goal."""


class _Preempted(_Stop):
    """A newer goal took over."""


class _ShuttingDown(_Stop):
    """The server shuts down."""


class _Refused(TrajectoryError):
    """The driver refused the trajectory before sending any of it (internal control flow)."""
