"""Limit violations: what is out of range, by how much, reported the same way everywhere.

The limits themselves belong to the robot description (:mod:`hybrid_description`); this module
holds what the kinematics reports when a value leaves them: :class:`LimitViolation`, the checks
:func:`check_range` and :func:`check_joint` and the tolerance :data:`LIMIT_TOLERANCE` every
limit check allows. A joint's violation is worded by the description's
:meth:`~hybrid_description.JointLimit.describe` (value, bound and the bound's source), the same
words the planner and the driver use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from hybrid_description import JointLimit

__all__ = ["LIMIT_TOLERANCE", "LimitViolation", "check_joint", "check_range"]

#: Slack allowed outside every limit (m or rad), so that a value computed exactly on a bound
#: is not rejected for its last bit.
LIMIT_TOLERANCE = 1e-12


@dataclass(frozen=True)
class LimitViolation:
    """One violated limit.

    Attributes:
        name: what is limited, e.g. ``"leg_b"``, ``"wrist_2"``, ``"leg_a gamma_x"``,
            ``"platform height OP_z"``.
        value: the value reached (SI: m or rad).
        lower: the lower bound (may be ``-inf``).
        upper: the upper bound (may be ``inf``).
        unit: ``"m"`` or ``"rad"``.
        limit: for a joint, its (effective) :class:`~hybrid_description.JointLimit`, which
            words the violation and names the bound's source; None for the passive joints
            and the platform height.
    """

    name: str
    value: float
    lower: float
    upper: float
    unit: str
    limit: Optional[JointLimit] = field(default=None, compare=False)

    @property
    def bound(self) -> float:
        """The bound passed: ``upper`` for a value above it, else ``lower``."""
        return self.upper if self.value > self.upper else self.lower

    @property
    def source(self) -> str:
        """Where the bound passed comes from (``"joint limit"``, ``"drive counts: <qc> qc"``).

        ``"passive joint limit"`` or ``"platform height limit"`` for the other limits.
        """
        if self.limit is not None:
            return self.limit.upper_source if self.value > self.upper else self.limit.lower_source
        return (
            "platform height limit"
            if self.name.startswith("platform")
            else ("passive joint limit")
        )

    @property
    def excess(self) -> float:
        """Distance outside the range, positive (same unit as value)."""
        return self.value - self.upper if self.value > self.upper else self.lower - self.value

    def __str__(self) -> str:
        if self.limit is not None:
            return self.limit.describe(self.value)
        above = self.value > self.upper
        bound = self.upper if above else self.lower
        op = ">" if above else "<"
        if self.unit == "rad":
            return (
                f"{self.name} {self.value:.3f} rad ({math.degrees(self.value):.1f} deg) {op} "
                f"{bound:.3f} rad ({math.degrees(bound):.1f} deg)"
            )
        return f"{self.name} {self.value:.3f} {self.unit} {op} {bound:.3f} {self.unit}"


def check_range(
    name: str,
    value: float,
    lower: float,
    upper: float,
    unit: str,
    tol: float = LIMIT_TOLERANCE,
) -> Optional[LimitViolation]:
    """Check one value against its range.

    Args:
        name: what is limited (the violation's name).
        value: the value reached.
        lower: the lower bound (may be ``-inf``).
        upper: the upper bound (may be ``inf``).
        unit: ``"m"`` or ``"rad"``.
        tol: slack allowed on both sides.

    Returns:
        A :class:`LimitViolation` if ``value`` is outside [lower - tol, upper + tol] or NaN,
        else None.
    """
    if not (lower - tol <= value <= upper + tol):
        return LimitViolation(name, float(value), float(lower), float(upper), unit)
    return None


def check_joint(
    limit: JointLimit, value: float, tol: float = LIMIT_TOLERANCE
) -> Optional[LimitViolation]:
    """Check a joint value against its (effective) limits.

    Returns:
        A :class:`LimitViolation` naming the joint, carrying ``limit`` (its words and the
        bound's source), if ``value`` is outside [lower - tol, upper + tol] or NaN, else None.
    """
    if not limit.contains(value, tol):
        return LimitViolation(
            limit.name, float(value), limit.lower, limit.upper, limit.unit, limit
        )
    return None
