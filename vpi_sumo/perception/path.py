"""The ego's planned path as a polyline, and the pedestrian's relation to it (pure geometry)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PathPoint:
    s: float  # arc length of the projection (m)
    offset: float  # signed perpendicular distance, + = left of the travel direction (m)
    tangent: tuple[float, float]
    normal_left: tuple[float, float]


class Polyline:
    """A polyline with arc-length parameterisation and point projection."""

    def __init__(self, points: list[tuple[float, float]] | np.ndarray) -> None:
        pts = np.asarray(points, dtype=float)
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6
        pts = pts[keep]
        if len(pts) < 2:
            raise ValueError("a path needs at least two distinct points")
        self.points = pts
        seg = np.diff(pts, axis=0)
        self._seg = seg
        self._len = np.linalg.norm(seg, axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(self._len)])
        self.length = float(self._cum[-1])

    def project(self, x: float, y: float) -> PathPoint:
        p = np.array([x, y])
        rel = p - self.points[:-1]
        u = np.clip(np.einsum("ij,ij->i", rel, self._seg) / (self._len**2), 0.0, 1.0)
        foot = self.points[:-1] + self._seg * u[:, None]
        d2 = np.einsum("ij,ij->i", p - foot, p - foot)
        i = int(np.argmin(d2))
        tx, ty = self._seg[i] / self._len[i]
        nx, ny = -ty, tx
        dx, dy = p - foot[i]
        return PathPoint(float(self._cum[i] + u[i] * self._len[i]), float(dx * nx + dy * ny), (tx, ty), (nx, ny))

    def point_at(self, s: float) -> tuple[float, float]:
        s = min(max(s, 0.0), self.length)
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._len) - 1)
        u = (s - self._cum[i]) / self._len[i]
        x, y = self.points[i] + self._seg[i] * u
        return float(x), float(y)

    def heading_at(self, s: float) -> float:
        s = min(max(s, 0.0), self.length)
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._len) - 1)
        tx, ty = self._seg[i] / self._len[i]
        return math.degrees(math.atan2(tx, ty)) % 360.0

    def as_tuples(self) -> tuple[tuple[float, float], ...]:
        return tuple((float(x), float(y)) for x, y in self.points)


def segment_intersection(a: Polyline, b: Polyline) -> tuple[float, float] | None:
    """Arc lengths (s_a, s_b) of the first crossing of two polylines, or None."""
    for i in range(len(a._len)):
        p, r = a.points[i], a._seg[i]
        for j in range(len(b._len)):
            q, s = b.points[j], b._seg[j]
            denom = r[0] * s[1] - r[1] * s[0]
            if abs(denom) < 1e-12:
                continue
            qp = q - p
            t = (qp[0] * s[1] - qp[1] * s[0]) / denom
            u = (qp[0] * r[1] - qp[1] * r[0]) / denom
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                return float(a._cum[i] + t * a._len[i]), float(b._cum[j] + u * b._len[j])
    return None
