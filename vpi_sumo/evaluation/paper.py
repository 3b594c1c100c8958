"""The published figures of the VLM-VPI paper (Pu, Xie, Liu) that the report sets beside ours.

Values are copied from the paper as summarised in the project's method specification; each block names
the paper table it comes from. Counts carry their denominator so a run of a different size can be compared
as a rate. Method keys are the project's reasoner names (``vpi_sumo.registry.REASONERS``); the Dataset 2
controller variants are ``rule`` (rule-based baseline), ``uniform`` (α = 1) and ``adaptive`` (α_demo).
"""

from __future__ import annotations

#: Table 3, Dataset 1 intent classification: accuracy, recall on non-yielding, FNR (percent).
TABLE3_INTENT: dict[str, tuple[float, float, float]] = {
    "rule_based": (78.4, 81.3, 18.7),
    "svm": (73.5, 75.0, 25.0),
    "lstm": (79.4, 81.8, 18.2),
    "capformer": (82.4, 84.6, 15.4),
    "vision_only": (82.8, 84.0, 16.0),
    "kinematics_only": (83.9, 85.3, 14.7),
    "zero_shot": (88.4, 89.8, 10.2),
    "few_shot": (92.3, 94.1, 5.9),
}

#: Dataset 2 (Tables 5–6): per age group and controller variant, (conflicts, FNR %, mean min TTC s).
DATASET2_N_PER_AGE = 60  # 60 scenarios per age group
DATASET2_NY_PER_AGE = 40  # the FNR denominators imply 40 non-yielding per group
DATASET2_BY_AGE: dict[str, dict[str, tuple[int, float, float]]] = {
    "child": {"rule": (18, 25.0, 2.1), "uniform": (10, 7.5, 3.6), "adaptive": (4, 7.5, 4.3)},
    "adult": {"rule": (9, 15.0, 2.9), "uniform": (2, 2.5, 4.5), "adaptive": (2, 2.5, 4.5)},
    "senior": {"rule": (15, 22.5, 2.4), "uniform": (11, 7.5, 3.9), "adaptive": (5, 7.5, 4.4)},
}

#: Dataset 2 α sensitivity (Tables 5–6): conflicts out of 60 per age group for each α.
ALPHA_SENSITIVITY_CONFLICTS: dict[str, dict[float, int]] = {
    "child": {1.0: 10, 1.2: 7, 1.4: 4, 1.6: 3},
    "senior": {1.0: 11, 1.2: 5, 1.4: 4},
}

#: Dataset 3 safety (Tables 9–10, Fig. 5): 200 scenarios, 108 yielding / 92 non-yielding.
DATASET3_N = 200
DATASET3_YIELDING = 108
DATASET3_CONFLICTS: dict[str, int] = {
    "rule_based": 124, "vision_only": 99, "kinematics_only": 85, "zero_shot": 57, "few_shot": 33,
}
DATASET3_MEDIAN_MIN_TTC_S: dict[str, float] = {
    "rule_based": 1.54, "vision_only": 2.04, "kinematics_only": 2.42, "zero_shot": 3.33, "few_shot": 3.97,
}
DATASET3_MEAN_MIN_TTC_S: dict[str, float] = {"rule_based": 1.92, "few_shot": 4.47}
DATASET3_FALSE_ALARMS: dict[str, int] = {  # out of the 108 yielding scenarios
    "rule_based": 8, "vision_only": 7, "kinematics_only": 7, "zero_shot": 4, "few_shot": 3,
}
#: Traversal time (s): yielding / non-yielding / combined (Tables 9–10).
DATASET3_TRAVERSAL_S: dict[str, tuple[float, float, float]] = {
    "rule_based": (11.2, 15.4, 13.5),
    "few_shot": (8.9, 14.5, 11.8),
}
NO_PEDESTRIAN_TRAVERSAL_S = 8.3  # same route with no pedestrian, 28.2 km/h over 15 m + 50 m
