"""Cubic Hermite interpolation between PVT points, as the EPOS2 performs it.

Between two successive reference points ``n-1 -> n`` with segment time
``T = T[n]`` the drive follows the cubic (notes §1.1)::

    P(t) = a (t - t0)^3 + b (t - t0)^2 + c (t - t0) + d,   t0 = segment end time
    d = P[n],  c = V[n]
    b = T^-2 (T (V[n-1] + 2 V[n]) - 3 (P[n] - P[n-1]))
    a = T^-3 (T (V[n-1] + V[n])  - 2 (P[n] - P[n-1]))

so that ``P(t0) = P[n]``, ``P'(t0) = V[n]``, ``P(t0 - T) = P[n-1]`` and
``P'(t0 - T) = V[n-1]``: position and velocity are continuous at every point.

Note on the notes' transcription: the notes print
``b = T^-2 (3 (P[n]-P[n-1]) + T (V[n] + 2 V[n-1]))`` and
``a = T^-3 (2 (P[n]-P[n-1]) + T (V[n] + V[n-1]))``. With ``t - t0`` running
over ``[-T, 0]`` that cubic does not pass through ``P[n-1]`` (for example
``P[n-1]=0, P[n]=10, V=0, T=10`` gives ``P(t0-T) = 20``), so the signs of the
position terms and the velocity weights of ``b`` are evidently a transcription
error. The form above is the unique cubic with the stated ``d``, ``c`` and
``t0`` that meets both end points; it is what is implemented.

Units: the drive mixes positions in qc, velocities in rpm and times in ms;
:meth:`HermiteSegment.from_pvt` converts rpm to qc/ms with the encoder
resolution (``qc/ms = rpm * counts_per_rev / 60000``). The generic
:class:`HermiteSegment` works in any consistent units.

The module holds one segment (:class:`HermiteSegment`), the position demand of a whole PVT
sequence (:func:`sample_pvt`), and array versions for many segments at once, used where whole
trajectories are checked or resampled: a Taylor shift of the power-form coefficients
(:func:`shift_coefficients`), the exact range of a cubic over an interval (:func:`cubic_range`,
:func:`position_ranges`) and the speed peaks (:func:`speed_peaks`). The vectorised cubic itself
(:func:`power_coefficients` about the segment start, :func:`cubic_position`,
:func:`cubic_velocity`, :func:`segment_index`, the accelerations at both ends
:func:`end_accelerations`) is :mod:`hybrid_description.hermite`'s, which the planner uses
too; it is re-exported here for the driver's layers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Tuple, Union

import numpy as np

from hybrid_description.hermite import (
    Coefficients,
    cubic_position,
    cubic_velocity,
    end_accelerations,
    power_coefficients,
    segment_index,
)

from .pvt import PvtPoint

__all__ = [
    "HermiteSegment",
    "rpm_to_counts_per_ms",
    "counts_per_ms_to_rpm",
    "Coefficients",
    "end_accelerations",
    "sample_pvt",
    "power_coefficients",
    "cubic_position",
    "cubic_velocity",
    "segment_index",
    "shift_coefficients",
    "cubic_range",
    "position_ranges",
    "speed_peaks",
]

ArrayLike = Union[float, np.ndarray, Sequence[float]]


def rpm_to_counts_per_ms(rpm: float, counts_per_rev: int) -> float:
    """Motor speed in rpm -> qc per ms."""
    return rpm * counts_per_rev / 60000.0


def counts_per_ms_to_rpm(qc_per_ms: float, counts_per_rev: int) -> float:
    """Motor speed in qc per ms -> rpm."""
    return qc_per_ms * 60000.0 / counts_per_rev


@dataclass(frozen=True)
class HermiteSegment:
    """The cubic between ``(p0, v0)`` at the segment start and ``(p1, v1)`` at its end.

    Attributes:
        p0: position at the start.
        v0: velocity at the start (position units per time unit).
        p1: position at the end.
        v1: velocity at the end.
        duration: segment time ``T`` (> 0).
    """

    p0: float
    v0: float
    p1: float
    v1: float
    duration: float

    def __post_init__(self) -> None:
        for name in ("p0", "v0", "p1", "v1", "duration"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"Hermite segment {name} must be finite, got {value!r}")
            object.__setattr__(self, name, value)
        if self.duration <= 0.0:
            raise ValueError(f"Hermite segment duration must be > 0, got {self.duration!r}")

    @classmethod
    def from_pvt(cls, start: PvtPoint, end: PvtPoint, counts_per_rev: int) -> "HermiteSegment":
        """The segment the drive interpolates from record ``start`` to record ``end``.

        Positions are in qc, velocities in qc/ms and the duration is
        ``end.time_ms`` in ms.

        Raises:
            ValueError: ``end`` is an end-of-sequence record (time 0).
        """
        if end.time_ms <= 0:
            raise ValueError("the segment end record has time 0 (end of sequence)")
        return cls(
            float(start.position),
            rpm_to_counts_per_ms(start.velocity, counts_per_rev),
            float(end.position),
            rpm_to_counts_per_ms(end.velocity, counts_per_rev),
            float(end.time_ms),
        )

    @property
    def coefficients(self) -> Tuple[float, float, float, float]:
        """``(a, b, c, d)`` of ``P = a s^3 + b s^2 + c s + d``, ``s = t - T`` (end-time form)."""
        T = self.duration
        dp = self.p1 - self.p0
        a = (T * (self.v0 + self.v1) - 2.0 * dp) / T**3
        b = (T * (self.v0 + 2.0 * self.v1) - 3.0 * dp) / T**2
        return a, b, self.v1, self.p1

    def _s(self, t: ArrayLike) -> np.ndarray:
        return np.asarray(t, dtype=float) - self.duration

    def position(self, t: ArrayLike) -> Union[float, np.ndarray]:
        """Position at time ``t`` after the segment start (scalar or array)."""
        a, b, c, d = self.coefficients
        s = self._s(t)
        out = ((a * s + b) * s + c) * s + d
        return float(out) if out.ndim == 0 else out

    def velocity(self, t: ArrayLike) -> Union[float, np.ndarray]:
        """First derivative at time ``t`` after the segment start."""
        a, b, c, _ = self.coefficients
        s = self._s(t)
        out = (3.0 * a * s + 2.0 * b) * s + c
        return float(out) if out.ndim == 0 else out

    def acceleration(self, t: ArrayLike) -> Union[float, np.ndarray]:
        """Second derivative at time ``t`` after the segment start."""
        a, b, _, _ = self.coefficients
        out = 6.0 * a * self._s(t) + 2.0 * b
        return float(out) if out.ndim == 0 else out

    def position_range(self) -> Tuple[float, float]:
        """``(min, max)`` of the position over the closed segment (exact)."""
        candidates = [0.0, self.duration]
        a, b, c, _ = self.coefficients
        # P'(s) = 3a s^2 + 2b s + c = 0 for s in [-T, 0]
        for s in _quadratic_roots(3.0 * a, 2.0 * b, c):
            if -self.duration < s < 0.0:
                candidates.append(s + self.duration)
        values = [float(self.position(t)) for t in candidates]
        return min(values), max(values)


def _quadratic_roots(a: float, b: float, c: float) -> Tuple[float, ...]:
    if a == 0.0:
        return () if b == 0.0 else (-c / b,)
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return ()
    root = math.sqrt(disc)
    # numerically stable form
    q = -0.5 * (b + math.copysign(root, b))
    roots = [q / a]
    if q != 0.0:
        roots.append(c / q)
    return tuple(roots)


def sample_pvt(points: Sequence[PvtPoint], counts_per_rev: int, t_ms: ArrayLike) -> np.ndarray:
    """Position demand (qc) the drive produces for a PVT sequence, at times ``t_ms``.

    ``t_ms`` is measured from the moment interpolation starts at ``points[0]``.
    Record ``k >= 1`` ends segment ``k`` after ``points[k].time_ms`` ms; the time
    field of ``points[0]`` is not used. An end record (time 0) stops the
    sequence; before 0 the first position and after the end the last position
    are held.

    Raises:
        ValueError: ``points`` is empty.
    """
    pts = list(points)
    if not pts:
        raise ValueError("no PVT points")
    ends = next((i for i, p in enumerate(pts[1:], start=1) if p.is_end), len(pts))
    pts = pts[:ends]
    t = np.atleast_1d(np.asarray(t_ms, dtype=float))
    out = np.empty_like(t)
    if len(pts) == 1:
        out.fill(pts[0].position)
        return out
    durations = np.array([p.time_ms for p in pts[1:]], dtype=float)
    starts = np.concatenate(([0.0], np.cumsum(durations)))
    segments = [
        HermiteSegment.from_pvt(pts[i], pts[i + 1], counts_per_rev) for i in range(len(pts) - 1)
    ]
    idx = segment_index(starts, t)
    for k, seg in enumerate(segments):
        mask = idx == k
        if mask.any():
            out[mask] = seg.position(np.clip(t[mask] - starts[k], 0.0, seg.duration))
    out[t <= 0.0] = pts[0].position
    out[t >= starts[-1]] = pts[-1].position
    return out


def shift_coefficients(coefficients: Coefficients, delta: ArrayLike) -> Coefficients:
    """The coefficients of ``Q(s) = P(s + delta)`` (a Taylor shift of the origin by ``delta``).

    Args:
        coefficients: ``(c0, c1, c2, c3)`` of ``P``, arrays.
        delta: the shift (same time unit), broadcast against the coefficients.

    Returns:
        ``(q0, q1, q2, q3)``.
    """
    c0, c1, c2, c3 = coefficients
    d = np.asarray(delta, dtype=float)
    q0 = ((c3 * d + c2) * d + c1) * d + c0
    q1 = (3.0 * c3 * d + 2.0 * c2) * d + c1
    q2 = 3.0 * c3 * d + c2
    return q0, q1, q2, c3 * np.ones_like(q0)


def cubic_range(coefficients: Coefficients, length: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """Exact ``(min, max)`` of ``c0 + c1 s + c2 s^2 + c3 s^3`` over ``0 <= s <= length``.

    The candidates are both ends and the roots of the derivative inside the interval
    (vectorised :func:`_quadratic_roots`).

    Args:
        coefficients: ``(c0, c1, c2, c3)``, arrays of one shape.
        length: interval lengths (>= 0), broadcast against the coefficients.

    Returns:
        ``(lowest, highest)`` arrays.
    """
    c0, c1, c2, c3 = (np.asarray(c, dtype=float) for c in coefficients)
    L = np.broadcast_to(np.asarray(length, dtype=float), c0.shape)

    def value(s: np.ndarray) -> np.ndarray:
        return cubic_position((c0, c1, c2, c3), s)

    end = value(L)
    lo, hi = np.minimum(c0, end), np.maximum(c0, end)
    # P'(s) = 3 c3 s^2 + 2 c2 s + c1 = 0, in the numerically stable form
    a, b, c = 3.0 * c3, 2.0 * c2, c1
    disc = b * b - 4.0 * a * c
    real = disc >= 0.0
    root = np.sqrt(np.where(real, disc, 0.0))
    q = -0.5 * (b + np.copysign(root, b))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(a != 0.0, q / a, np.nan)
        r2 = np.where(q != 0.0, c / q, np.nan)
    for r in (r1, r2):
        inside = real & np.isfinite(r) & (r > 0.0) & (r < L)
        if inside.any():
            v = value(np.where(inside, r, 0.0))
            lo = np.where(inside, np.minimum(lo, v), lo)
            hi = np.where(inside, np.maximum(hi, v), hi)
    return lo, hi


def position_ranges(
    p0: ArrayLike, v0: ArrayLike, p1: ArrayLike, v1: ArrayLike, duration: ArrayLike
) -> Tuple[np.ndarray, np.ndarray]:
    """Exact ``(min, max)`` position of many segments (:meth:`HermiteSegment.position_range`).

    Args:
        p0: start positions.
        v0: start velocities (position units per time unit).
        p1: end positions.
        v1: end velocities.
        duration: segment times ``T`` (> 0).

    Returns:
        ``(lowest, highest)`` arrays of the broadcast shape of the arguments.
    """
    coefficients = power_coefficients(p0, v0, p1, v1, duration)
    return cubic_range(coefficients, duration)


def speed_peaks(
    p0: ArrayLike, v0: ArrayLike, p1: ArrayLike, v1: ArrayLike, duration: ArrayLike
) -> np.ndarray:
    """Largest ``|P'(s)|`` over each segment: the highest speed the drive's cubic reaches.

    ``P'(s) = c1 + 2 c2 s + 3 c3 s^2`` is a parabola: its extreme lies at both ends or at
    ``s = -c2 / (3 c3)`` when that is inside the segment.

    Args:
        p0: start positions.
        v0: start velocities (position units per time unit).
        p1: end positions.
        v1: end velocities.
        duration: segment times ``T`` (> 0).

    Returns:
        An array of the broadcast shape of the arguments (position units per time unit).
    """
    coefficients = power_coefficients(p0, v0, p1, v1, duration)
    c0, c1, c2, c3 = coefficients
    T = np.broadcast_to(np.asarray(duration, dtype=float), c0.shape)
    peak = np.maximum(np.abs(c1), np.abs(cubic_velocity(coefficients, T)))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(c3 != 0.0, -c2 / (3.0 * c3), np.nan)
    inside = np.isfinite(s) & (s > 0.0) & (s < T)
    if inside.any():
        middle = np.abs(cubic_velocity(coefficients, np.where(inside, s, 0.0)))
        peak = np.where(inside, np.maximum(peak, middle), peak)
    return peak
