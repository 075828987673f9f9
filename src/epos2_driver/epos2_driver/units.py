"""Joint values (SI) <-> EPOS2 device units, one :class:`AxisScaling` per axis.

Device units are those of the PVT record: position in quadrature counts (qc) of the motor
encoder, velocity in rpm of the motor shaft. The transmission (counts per rev, gear ratio,
screw lead, direction, zero position) is the robot description's
:class:`hybrid_description.Actuator`, which owns the conversion formulas::

    qc  = direction * (q - zero_position) * counts_per_rev * gear_ratio / travel
    rpm = direction * v * gear_ratio * 60 / travel      (travel = screw_lead, or 2 pi rad)

For the legs of the prototype this is the conventions'
``qc = (q_sync - q) / (0.005 / (2000 * 9))``. An :class:`AxisScaling` adds what belongs to
the drive: rounding to the nearest integer (ties to even) and refusing non-finite values or
results outside the PVT field types (int32 qc, int24 rpm) with
:class:`~.errors.UnitRangeError`. :func:`axis_scalings` builds all seven from a
:class:`hybrid_description.RobotDescription`. The ``*_array`` methods convert many values at
once with the actuator's own formulas (no rounding, no range check), for whole trajectories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Tuple, cast

import numpy as np
from numpy.typing import ArrayLike

from hybrid_description import Actuator, RobotDescription

from .errors import UnitRangeError
from .protocol.pvt import POSITION_MAX, POSITION_MIN, VELOCITY_MAX, VELOCITY_MIN

__all__ = ["AxisScaling", "axis_scalings"]


@dataclass(frozen=True)
class AxisScaling:
    """Scaling between one joint (SI) and its EPOS2 drive (qc, rpm).

    Attributes:
        actuator: the joint's drive train from the robot description.
    """

    actuator: Actuator

    # ------------------------------------------------------------------ factors
    @property
    def name(self) -> str:
        """The joint name."""
        return self.actuator.joint

    @property
    def counts_per_rev(self) -> int:
        """Qc per motor revolution."""
        return self.actuator.counts_per_rev

    @property
    def count_lower(self) -> int:
        """Lowest allowed motor position, qc."""
        return self.actuator.count_lower

    @property
    def count_upper(self) -> int:
        """Highest allowed motor position, qc."""
        return self.actuator.count_upper

    @property
    def joint_unit(self) -> str:
        """``"m"`` for a prismatic joint, ``"rad"`` for a revolute one."""
        return self.actuator.joint_unit

    @property
    def counts_per_unit(self) -> float:
        """Signed qc per joint unit (m or rad), including the direction."""
        return self.actuator.direction * self.actuator.counts_per_unit

    # -------------------------------------------------------------- conversions
    def _finite(self, quantity: str, value: float) -> float:
        try:
            fvalue = float(value)
        except (TypeError, ValueError):
            raise UnitRangeError(self.name, quantity, value, "is not a number") from None
        if not math.isfinite(fvalue):
            raise UnitRangeError(self.name, quantity, value, "is not finite")
        return fvalue

    def counts_exact(self, position: float) -> float:
        """Unrounded motor position in qc for the joint ``position`` (m or rad)."""
        return self.actuator.to_counts(self._finite("position", position))

    def position_to_counts(self, position: float) -> int:
        """Joint position (m or rad) -> absolute motor position in qc (int32).

        Raises:
            UnitRangeError: ``position`` is not finite or the result does not fit an int32.
        """
        qc = round(self.counts_exact(position))
        if not POSITION_MIN <= qc <= POSITION_MAX:
            raise UnitRangeError(
                self.name,
                "position",
                position,
                f"gives {qc} qc, outside int32 [{POSITION_MIN}, {POSITION_MAX}]",
            )
        return int(qc)

    def counts_to_position(self, counts: float) -> float:
        """Motor position in qc -> joint position (m or rad)."""
        return self.actuator.from_counts(float(counts))

    def rpm_exact(self, velocity: float) -> float:
        """Unrounded motor rpm for the joint ``velocity`` (m/s or rad/s)."""
        return self.actuator.to_rpm(self._finite("velocity", velocity))

    def velocity_to_rpm(self, velocity: float) -> int:
        """Joint velocity (m/s or rad/s) -> motor velocity in rpm (int24).

        Raises:
            UnitRangeError: ``velocity`` is not finite or the result does not fit the int24
                velocity field.
        """
        rpm = round(self.rpm_exact(velocity))
        if not VELOCITY_MIN <= rpm <= VELOCITY_MAX:
            raise UnitRangeError(
                self.name,
                "velocity",
                velocity,
                f"gives {rpm} rpm, outside int24 [{VELOCITY_MIN}, {VELOCITY_MAX}]",
            )
        return int(rpm)

    def rpm_to_velocity(self, rpm: float) -> float:
        """Motor velocity in rpm -> joint velocity (m/s or rad/s)."""
        return self.actuator.from_rpm(float(rpm))

    # ------------------------------------------------------- many values at once
    def counts_exact_array(self, positions: ArrayLike) -> np.ndarray:
        """Unrounded qc of many joint positions (:meth:`Actuator.to_counts` on the array)."""
        return _elementwise(self.actuator.to_counts, positions)

    def counts_to_position_array(self, counts: ArrayLike) -> np.ndarray:
        """Joint positions of many motor positions in qc (:meth:`Actuator.from_counts`)."""
        return _elementwise(self.actuator.from_counts, counts)

    def rpm_exact_array(self, velocities: ArrayLike) -> np.ndarray:
        """Unrounded motor rpm of many joint velocities (:meth:`Actuator.to_rpm`)."""
        return _elementwise(self.actuator.to_rpm, velocities)

    def rpm_to_velocity_array(self, rpm: ArrayLike) -> np.ndarray:
        """Joint velocities of many motor velocities in rpm (:meth:`Actuator.from_rpm`)."""
        return _elementwise(self.actuator.from_rpm, rpm)


def _elementwise(formula: Callable[[float], float], values: ArrayLike) -> np.ndarray:
    """``formula`` applied to a whole float64 array at once.

    The :class:`~hybrid_description.Actuator` conversions are branch-free arithmetic, which
    numpy broadcasts: the same operations in the same order as on one float, so every element
    is bit-identical to the scalar conversion. (They are annotated for a float; the cast says
    an array goes through.)
    """
    return np.asarray(formula(cast(float, np.asarray(values, dtype=float))), dtype=float)


def axis_scalings(description: RobotDescription) -> Tuple[AxisScaling, ...]:
    """One :class:`AxisScaling` per joint of ``description``, in joint order."""
    return tuple(AxisScaling(actuator) for actuator in description.actuators)
