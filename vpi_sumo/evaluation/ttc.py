"""Time-to-collision of the paper's Eq. 11, pure functions.

    TTC_t = d_t / (−ḋ_t)   if ḋ_t < 0,   undefined otherwise                          (Eq. 11)

ḋ_t is the backward finite difference (d_t − d_{t−1}) / Δt, so the first sample has no TTC. Undefined values
are ``None``; the episode's figure is the minimum over the defined ones.
"""

from __future__ import annotations

from collections.abc import Sequence


def ttc(d: float, d_dot: float) -> float | None:
    """Eq. 11: ``d / (−d_dot)`` while the gap closes (``d_dot < 0``), else None."""
    if d_dot < 0.0:
        return max(d, 0.0) / -d_dot
    return None


def ttc_series(distances: Sequence[float], dt: float, mask: Sequence[bool] | None = None) -> list[float | None]:
    """Eq. 11 at every sample, ḋ by backward difference; samples where ``mask`` is False are None.

    The mask lets the caller restrict TTC to the steps where a collision course is geometrically possible
    (the pedestrian inside the ego's path corridor ahead, see docs/metrics.md).
    """
    if dt <= 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    if mask is not None and len(mask) != len(distances):
        raise ValueError(f"mask has {len(mask)} samples, distances {len(distances)}")
    out: list[float | None] = [None]
    for i in range(1, len(distances)):
        if mask is not None and not mask[i]:
            out.append(None)
            continue
        out.append(ttc(distances[i], (distances[i] - distances[i - 1]) / dt))
    return out[: len(distances)]


def min_ttc(series: Sequence[float | None]) -> float | None:
    """Smallest defined TTC of a series, None when TTC was never defined."""
    defined = [v for v in series if v is not None]
    return min(defined) if defined else None
