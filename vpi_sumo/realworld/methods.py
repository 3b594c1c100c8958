"""The method names of ``vpi-sumo realworld jaad``, in the order of its tables: names only, so that the command
line can list them without importing the evaluation (pandas, scikit-learn)."""

from __future__ import annotations

from vpi_sumo.baselines.models import MODEL_NAMES

REASONER_METHODS: tuple[str, ...] = ("vision_only", "kinematics_only", "zero_shot", "few_shot", "rule_based")
#: the references: majority class and the trivial-rule ceilings (``ceilings.py``)
CEILINGS: tuple[str, ...] = ("majority", "best_kinematic_threshold", "best_annotation_tag")
SIM_METHODS: tuple[str, ...] = tuple(f"{m}_sim" for m in MODEL_NAMES)
JAAD_METHODS: tuple[str, ...] = tuple(f"{m}_jaad" for m in MODEL_NAMES)
BASELINE_METHODS: tuple[str, ...] = SIM_METHODS + JAAD_METHODS
METHODS: tuple[str, ...] = REASONER_METHODS + CEILINGS + BASELINE_METHODS
#: default cap on the JAAD-trained networks' training windows (one per pedestrian) per fold (0 = every window)
DEFAULT_MAX_TRAIN = 300
