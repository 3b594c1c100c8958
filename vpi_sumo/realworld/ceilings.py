"""Trivial reference predictors for context, cross-validated on the development split (scikit-learn).

- ``majority``: the training folds' majority class;
- ``best_kinematic_threshold``: one threshold on ONE of the window's kinematic features (the evidence the
  built-in reasoner computes from the adapted log, plus the box's height and offset in the image);
- ``best_annotation_tag``: one rule "tag == value" on ONE human tag at the window's last frame.

Each fold picks the feature (and its threshold / value) with the best balanced accuracy on its training folds
(a depth-1 decision tree with balanced class weights per candidate), then predicts the held-out fold. Folds
are grouped by VIDEO (StratifiedGroupKFold), so overlapping windows of one pedestrian, and pedestrians of one
scene, never sit on both sides. These are not the supervised baselines (baselines.py trains those): they say
how far one number or one tag already goes on this data.

In JAAD_all the bystanders carry no behaviour tags, and "tag missing" would identify them (all bystanders are
non-crossing), so there the tag rule may use only tags every track has (occlusion, appearance pose / phone,
scene and ego tags).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from vpi_sumo.errors import InputError
from vpi_sumo.realworld.methods import CEILINGS
from vpi_sumo.realworld.protocol import Sample
from vpi_sumo.reasoning.kinematics import KinematicEvidence

BEHAVIOUR_TAG_FEATURES: tuple[str, ...] = ("look", "action", "cross", "hand_gesture", "nod", "reaction")
COMMON_TAG_FEATURES: tuple[str, ...] = ("occlusion", "pose", "phone", "scene_crosswalk", "scene_ped_sign",
                                        "scene_stop_sign", "scene_traffic_light", "ego_action")


def _sklearn():
    try:
        from sklearn.model_selection import StratifiedGroupKFold
        from sklearn.tree import DecisionTreeClassifier
    except ModuleNotFoundError:
        raise InputError("the reference predictors need scikit-learn (pip install 'vpi_sumo[baselines]'); "
                         f"leave {', '.join(CEILINGS)} out of --methods to run without it") from None
    return StratifiedGroupKFold, DecisionTreeClassifier


def kinematic_features(evidence: KinematicEvidence, sample: Sample) -> dict[str, float]:
    """One row of candidate numbers for the threshold rule (nan = not measurable in this window)."""
    box = sample.track.boxes[sample.last]
    meta = sample.video.meta
    return {
        "approach_speed": evidence.approach_speed,
        "ped_speed": evidence.ped_speed,
        "accel_trend": evidence.accel_trend,
        "toward_vehicle_speed": evidence.toward_vehicle_speed,
        "closure_rate": evidence.closure_rate,
        "direction_consistency": evidence.direction_consistency,
        "standing_fraction": evidence.standing_fraction,
        "distance_m": evidence.distance_m,
        "abs_lateral_m": abs(evidence.lateral_m) if evidence.lateral_m is not None else math.nan,
        "ego_speed": evidence.ego_speed,
        "box_height_frac": (box[3] - box[1]) / meta.height,
        "box_offset_frac": abs((box[0] + box[2]) / 2.0 - meta.width / 2.0) / meta.width,
    }


def tag_features(sample: Sample) -> dict[str, str]:
    """The human tags at the window's last frame ("" = not annotated for this track)."""
    track, i, frame = sample.track, sample.last, sample.end_frame
    row = {name: (track.behaviour[name][i] if name in track.behaviour else "") for name in BEHAVIOUR_TAG_FEATURES}
    pose, phone = "", ""
    if track.appearance is not None:
        flags = track.appearance.at(frame)
        if flags is not None:
            poses = ("pose_front", "pose_back", "pose_left", "pose_right")
            pose = next((p[5:] for p in poses if flags[p]), "none")
            phone = str(flags["phone"])
    traffic = sample.video.traffic
    scene = {}
    if traffic is not None and 0 <= frame < len(traffic.ped_crossing):
        scene = {"scene_crosswalk": str(traffic.ped_crossing[frame]),
                 "scene_ped_sign": str(traffic.ped_sign[frame]), "scene_stop_sign": str(traffic.stop_sign[frame]),
                 "scene_traffic_light": traffic.traffic_light[frame]}
    actions = sample.video.vehicle_actions
    row.update(occlusion=track.occlusion[i], pose=pose, phone=phone,
               ego_action=actions[min(frame, len(actions) - 1)], **scene)
    return row


@dataclass
class CeilingResult:
    prediction: np.ndarray  # 0/1 per sample
    score: np.ndarray  # P(crossing) per sample (nan for the majority rule)
    chosen: list[str]  # per fold: the rule picked on its training folds


def _balanced_accuracy(y: np.ndarray, p: np.ndarray) -> float:
    rates = [float(np.mean(p[y == c] == c)) for c in (0, 1) if np.any(y == c)]
    return float(np.mean(rates)) if rates else math.nan


def folds(y: np.ndarray, groups: Sequence[str], k: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(train, test) index pairs, grouped by ``groups`` and stratified by ``y``; k shrinks to the number of
    groups when there are fewer."""
    StratifiedGroupKFold, _ = _sklearn()
    n_groups = len(set(groups))
    k = min(k, n_groups)
    if k < 2:
        raise InputError(f"cross-validation: {n_groups} video(s), need at least 2")
    splitter = StratifiedGroupKFold(n_splits=k, shuffle=True, random_state=seed)
    return list(splitter.split(np.zeros(len(y)), y, groups=list(groups)))


def best_single_feature(X: pd.DataFrame, y: np.ndarray, splits: list[tuple[np.ndarray, np.ndarray]],
                        seed: int = 0) -> CeilingResult:
    """Per fold: the one column whose depth-1 tree has the best training balanced accuracy predicts the test
    fold. ``X`` is numeric (nan allowed)."""
    _, DecisionTreeClassifier = _sklearn()
    pred = np.zeros(len(y), dtype=int)
    score = np.full(len(y), math.nan)
    chosen = []
    for train, test in splits:
        y_tr = y[train]
        if len(set(y_tr)) < 2:  # one class only: predict it
            pred[test] = int(y_tr[0])
            score[test] = float(y_tr[0])
            chosen.append("(one class)")
            continue
        best: tuple[float, str, object] | None = None
        for column in X.columns:
            x_tr = X[column].to_numpy(dtype=float)[train].reshape(-1, 1)
            if np.all(np.isnan(x_tr)):
                continue
            tree = DecisionTreeClassifier(max_depth=1, class_weight="balanced", random_state=seed).fit(x_tr, y_tr)
            bal = _balanced_accuracy(y_tr, tree.predict(x_tr))
            if best is None or bal > best[0] + 1e-12:
                best = (bal, column, tree)
        assert best is not None
        _, column, tree = best
        x_te = X[column].to_numpy(dtype=float)[test].reshape(-1, 1)
        pred[test] = tree.predict(x_te)
        score[test] = tree.predict_proba(x_te)[:, list(tree.classes_).index(1)]
        chosen.append(describe_stump(tree, column))
    return CeilingResult(pred, score, chosen)


def describe_stump(tree: object, column: str) -> str:
    """'crossing if <column> > <threshold>' (or <=) for a fitted depth-1 tree."""
    t = tree.tree_  # type: ignore[attr-defined]
    if t.node_count < 3:
        return f"{column}: no split (always {'crossing' if tree.classes_[0] == 1 else 'not crossing'})"  # type: ignore[attr-defined]
    left = t.children_left[0]
    left_class = tree.classes_[int(np.argmax(t.value[left][0]))]  # type: ignore[attr-defined]
    side = "<=" if left_class == 1 else ">"
    return f"crossing if {column} {side} {t.threshold[0]:.3g}"


def majority(y: np.ndarray, splits: list[tuple[np.ndarray, np.ndarray]]) -> CeilingResult:
    pred = np.zeros(len(y), dtype=int)
    chosen = []
    for train, test in splits:
        cls = int(np.mean(y[train]) >= 0.5)
        pred[test] = cls
        chosen.append("crossing" if cls else "not crossing")
    return CeilingResult(pred, np.full(len(y), math.nan), chosen)


def one_hot(tags: pd.DataFrame) -> pd.DataFrame:
    """``tag=value`` indicator columns (0/1) for every value seen; "" (not annotated) gets no column."""
    cols = {}
    for name in tags.columns:
        for value in sorted(set(tags[name]) - {""}):
            cols[f"{name}={value}"] = (tags[name] == value).astype(float)
    return pd.DataFrame(cols, index=tags.index)


def run_ceilings(names: Sequence[str], samples: Sequence[Sample], kin: pd.DataFrame, tags: pd.DataFrame,
                 subset: str, k: int = 5, seed: int = 0) -> dict[str, CeilingResult]:
    """The requested reference predictors on ``samples`` (one subset), cross-validated by video."""
    y = np.array([s.crossing for s in samples], dtype=int)
    splits = folds(y, [s.video_id for s in samples], k, seed)
    out: dict[str, CeilingResult] = {}
    for name in names:
        if name == "majority":
            out[name] = majority(y, splits)
        elif name == "best_kinematic_threshold":
            out[name] = best_single_feature(kin, y, splits, seed)
        elif name == "best_annotation_tag":
            allowed = list(COMMON_TAG_FEATURES) + (list(BEHAVIOUR_TAG_FEATURES) if subset == "beh" else [])
            out[name] = best_single_feature(one_hot(tags[[c for c in allowed if c in tags.columns]]), y, splits,
                                            seed)
        else:
            raise InputError(f"unknown reference predictor {name!r} (known: {', '.join(CEILINGS)})")
    return out
