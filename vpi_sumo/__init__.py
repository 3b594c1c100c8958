"""vpi_sumo: vision-language pedestrian-intent reasoning and tiered braking, closed-loop in SUMO."""

from __future__ import annotations

__version__ = "0.1.0"
