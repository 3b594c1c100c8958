"""Measuring a describer against ground truth on rendered frames (issue 3, item 5).

Frames are drawn on the project network along the south approach, heading north toward the junction: one
pedestrian per frame, ages balanced, camera distance uniform in 5-30 m, half of the frames with a parked car
placed on the line of sight. Ground truth comes from the scene (age, cues, the proximity class of the ground
point) and, for occlusion, from the renderer itself: the share of the figure's clothing pixels that stay
visible with the car present. The describer sees only the frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vpi_sumo.records import AGE_GROUPS, PedestrianView, SceneSnapshot, VehicleView, VisualCues, heading_to_unit
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import render_front
from vpi_sumo.render.geometry import SceneGeometry, classify_ground
from vpi_sumo.vision.base import VisionDescriber
from vpi_sumo.vision.builtin import gaze_class, orientation_class

HEIGHT_RANGES = {"child": (1.1, 1.4), "adult": (1.6, 1.9), "senior": (1.55, 1.8)}
SHOULDER_RANGES = {"child": (0.28, 0.35), "adult": (0.40, 0.48), "senior": (0.38, 0.46)}
EGO_LENGTH = 4.6
CAMERA_BEHIND_BUMPER = EGO_LENGTH / 2 - 1.2
OCCLUDED_BELOW = 0.9  # ground truth "occluded" when less than 90 % of the figure stays visible
HIDDEN_BELOW = 0.05  # and "not visible" below 5 %


@dataclass(frozen=True)
class Layout:
    """Where things are on the south approach of the project's 4-arm junction (read from the geometry)."""

    curb_x: float  # road edge, |x|
    sidewalk_outer_x: float
    crossing_y: tuple[float, float]  # south crosswalk, y range
    lane_centres: tuple[float, float]  # northbound lanes, inner and curb lane


def layout_from_geometry(geo: SceneGeometry) -> Layout:
    cx, cy = geo.centre
    south = [c for c in geo.crossing_polys if c[:, 1].mean() < cy and abs(c[:, 0].mean() - cx) < 1.0]
    if not south:
        raise ValueError(f"{geo.source}: no crosswalk on the south arm of the main junction")
    cross = south[0]
    curb = min(abs(c[:, 0].mean() - cx) for c in geo.curb_lines if c[:, 1].max() < cy and np.ptp(c[:, 0]) < 0.5)
    walks = [p for p in geo.sidewalk_polys if p[:, 1].max() < cross[:, 1].min() and p[:, 0].min() > cx]
    outer = max(float(p[:, 0].max()) for p in walks) - cx if walks else curb + 2.0
    lane_w = curb / 2.0
    return Layout(curb_x=curb, sidewalk_outer_x=outer,
                  crossing_y=(float(cross[:, 1].min()), float(cross[:, 1].max())),
                  lane_centres=(cx + lane_w / 2.0, cx + 1.5 * lane_w))


@dataclass
class EvalFrame:
    image: np.ndarray
    truth: dict[str, Any]


def _truth_cues(cam: PinholeCamera, ped: PedestrianView, proximity: str) -> dict[str, str]:
    pc = cam.to_camera(np.array([[ped.x, ped.y, 0.0]]))[0]
    x, z = float(pc[0]), float(pc[2])
    n = math.hypot(x, z)
    e = (-x / n, -z / n)
    to_path = (-1.0 if x > 0 else 1.0, 0.0)

    def cam2(heading: float) -> tuple[float, float]:
        ux, uy = heading_to_unit(heading)
        return (ux * cam.right[0] + uy * cam.right[1], ux * cam.forward[0] + uy * cam.forward[1])

    gaze = "down" if ped.cues.phone else gaze_class(cam2(ped.cues.gaze_heading_deg), e, to_path)
    in_road = proximity in ("on the crosswalk", "in the roadway")
    return {"orientation": orientation_class(cam2(ped.cues.body_heading_deg), to_path, in_road), "gaze": gaze,
            "distance_m": z, "lateral_m": x}


def _figure_pixels(geo: SceneGeometry, cam: PinholeCamera, snap: SceneSnapshot) -> int:
    """Pixels the pedestrian changes in this scene (render with and without them)."""
    with_ped = render_front(geo, snap, cam)
    without = render_front(geo, SceneSnapshot(snap.t, snap.ego, snap.vehicles, ()), cam)
    return int(np.count_nonzero((with_ped != without).any(axis=2)))


@dataclass(frozen=True)
class EvalScene:
    snapshot: SceneSnapshot
    camera: PinholeCamera
    pedestrian: PedestrianView
    occluder: bool


def make_scene(geo: SceneGeometry, index: int, seed: int = 0, occlusion_share: float = 0.5,
               lay: Layout | None = None) -> EvalScene:
    """Scene ``index`` of the seeded evaluation set (each index has its own random stream)."""
    rng = np.random.default_rng([seed, index])
    lay = lay or layout_from_geometry(geo)
    cx0, cy0 = geo.centre
    age = AGE_GROUPS[index % 3]
    occlude = bool((index // 3) % 2 == 1 and rng.random() < occlusion_share * 2)
    z = float(rng.uniform(5.0, 30.0))
    place = "side" if occlude else str(rng.choice(["side", "side", "curb", "crosswalk", "roadway"]))
    side = 1.0 if (occlude or rng.random() < 0.6) else -1.0
    ego_x = lay.lane_centres[0] if occlude else float(rng.choice(lay.lane_centres))
    if place == "crosswalk":
        py = float(rng.uniform(lay.crossing_y[0] + 0.3, lay.crossing_y[1] - 0.3))
        px = cx0 + float(rng.uniform(-lay.curb_x + 0.5, lay.curb_x - 0.5))
    else:
        py = float(rng.uniform(cy0 - 70.0, lay.crossing_y[0] - 1.0))
        if place == "curb":
            off = float(rng.uniform(lay.curb_x + 0.1, lay.curb_x + 0.7))
        elif place == "roadway":
            off = float(rng.uniform(lay.curb_x * 0.45, lay.curb_x - 0.4))
        else:
            off = float(rng.uniform(lay.curb_x + 0.9, lay.sidewalk_outer_x - 0.3))
        px = cx0 + side * off
    # keep the pedestrian inside the 120 deg field of view (with a margin): lateral <= 0.85 z tan 60 deg
    lateral = abs(px - ego_x)
    z = max(z, lateral / (0.85 * math.tan(math.radians(60.0))))
    if place == "crosswalk":
        z = max(z, 5.0)
    cam_y = py - z
    ego = VehicleView("ego", "ego", ego_x, cam_y + CAMERA_BEHIND_BUMPER, 0.0, length=EGO_LENGTH)
    cam = PinholeCamera.from_ego(ego)
    lo, hi = HEIGHT_RANGES[age]
    height = float(rng.uniform(lo, hi))
    slo, shi = SHOULDER_RANGES[age]
    senior = age == "senior"
    to_path = 270.0 if px > cam.x else 90.0
    body_kind = str(rng.choice(["facing", "parallel", "away"]))
    body = {"facing": to_path, "parallel": float(rng.choice([0.0, 180.0])), "away": (to_path + 180) % 360}[
        body_kind] + float(rng.normal(0, 12))
    to_cam = math.degrees(math.atan2(cam.x - px, cam.y - py)) % 360
    gaze_kind = str(rng.choice(["vehicle", "roadway", "away", "body"]))
    gaze = {"vehicle": to_cam, "roadway": to_path, "away": (to_path + 180) % 360, "body": body}[gaze_kind]
    gaze += float(rng.normal(0, 10))
    cues = VisualCues(body % 360, gaze % 360, "walking" if rng.random() < 0.5 else "standing",
                      "raised_hand" if rng.random() < 0.2 else "none", bool(rng.random() < 0.2))
    ped = PedestrianView(f"ped{index}", px, py, height, float(rng.uniform(slo, shi)), age, cues,
                         walk_phase=float(rng.uniform(0, 2 * math.pi)),
                         stooped=senior and rng.random() < 0.5, cane=senior and rng.random() < 0.4)
    vehicles: tuple[VehicleView, ...] = ()
    if occlude:
        car_x = cx0 + side * lay.lane_centres[1]
        zc = z * (car_x - cam.x) / (px - cam.x) + float(rng.uniform(-4.0, 3.0))
        centre_y = cam.y + zc
        vehicles = (VehicleView("parked0", "parked", car_x, centre_y + EGO_LENGTH / 2, 0.0,
                                height=float(rng.uniform(1.2, 1.5)), color=(60, 60, 170)),)
    if rng.random() < 0.3:  # oncoming traffic as a distractor
        vehicles += (VehicleView("onc", "vehicle", cx0 - lay.lane_centres[1], py + float(rng.uniform(5, 40)),
                                 180.0, color=(200, 200, 200)),)
    return EvalScene(SceneSnapshot(0.0, ego, vehicles, (ped,)), cam, ped, occlude)


def generate_frames(geo: SceneGeometry, n: int, seed: int = 0, occlusion_share: float = 0.5):
    """Yield ``n`` EvalFrames (balanced ages, distances U(5, 30) m, occlusion on for ``occlusion_share``)."""
    lay = layout_from_geometry(geo)
    for i in range(n):
        sc = make_scene(geo, i, seed, occlusion_share, lay)
        ped, cam, ego = sc.pedestrian, sc.camera, sc.snapshot.ego
        img = render_front(geo, sc.snapshot, cam)
        visible = 1.0
        if sc.occluder:
            full = _figure_pixels(geo, cam, SceneSnapshot(0.0, ego, (), (ped,)))
            visible = _figure_pixels(geo, cam, sc.snapshot) / full if full else 0.0
        cues = ped.cues
        truth = {"age": ped.age_group, "height_m": ped.height_m, "posture": cues.posture,
                 "gesture": "raised hand" if cues.gesture == "raised_hand" else "none",
                 "distraction": "phone" if cues.phone else "none",
                 "proximity": classify_ground(geo, ped.x, ped.y), "occluded": visible < OCCLUDED_BELOW,
                 "visible_share": round(visible, 3), "visible": visible >= HIDDEN_BELOW,
                 "occluder": sc.occluder, "stooped": ped.stooped, "cane": ped.cane}
        truth.update(_truth_cues(cam, ped, truth["proximity"]))
        yield EvalFrame(img, truth)


def _base_proximity(p: str) -> str:
    for base in ("on the crosswalk", "at the curb", "on the sidewalk", "in the roadway"):
        if p.startswith(base):
            return base
    return p or "unknown"


def evaluate(describer: VisionDescriber, geo: SceneGeometry, n: int = 300, seed: int = 0) -> pd.DataFrame:
    """One row per frame: ground truth, what the describer said, and whether each attribute matched."""
    rows = []
    for fr in generate_frames(geo, n, seed):
        d = describer.describe(fr.image)
        t = fr.truth
        row = {f"true_{k}": v for k, v in t.items()}
        row["detected"] = bool(d.pedestrians)
        if d.pedestrians:
            p = d.pedestrians[0]
            row.update(pred_age=p.demographic or "unknown", pred_height_m=p.height_m, pred_distance_m=p.distance_m,
                       pred_lateral_m=p.lateral_m, pred_orientation=p.orientation or "unknown",
                       pred_gaze=p.gaze or "unknown", pred_posture=p.posture or "unknown",
                       pred_gesture=p.gesture or "unknown", pred_distraction=p.distraction or "unknown",
                       pred_proximity=_base_proximity(p.proximity), pred_occluded=p.occluded)
        else:
            row.update(pred_age="not detected", pred_orientation="not detected", pred_gaze="not detected",
                       pred_posture="not detected", pred_gesture="not detected",
                       pred_distraction="not detected", pred_proximity="not detected", pred_occluded=None)
        row["latency_ms"] = d.latency_s * 1000.0
        rows.append(row)
    return pd.DataFrame(rows)


ATTRIBUTES = ("age", "proximity", "orientation", "gaze", "posture", "gesture", "distraction")


def stratum(df: pd.DataFrame) -> pd.Series:
    near = df["true_distance_m"] <= 20.0
    occ = df["true_occluded"].astype(bool)
    return np.where(occ, "occluded", np.where(near, "unoccluded <= 20 m", "unoccluded 20-30 m"))


def accuracy_table(df: pd.DataFrame) -> pd.DataFrame:
    """Accuracy per attribute and stratum (rows: strata; a missed pedestrian counts as wrong)."""
    s = stratum(df)
    out = {}
    groups = {"unoccluded <= 20 m": s == "unoccluded <= 20 m", "unoccluded 20-30 m": s == "unoccluded 20-30 m",
              "occluded": s == "occluded",
              "occluded, >= 5 % visible": (s == "occluded") & df["true_visible"].astype(bool)}
    for name, mask in groups.items():
        sub = df[mask]
        rec = {"frames": len(sub), "detected": sub["detected"].mean() if len(sub) else float("nan")}
        for a in ATTRIBUTES:
            rec[a] = (sub[f"true_{a}"] == sub[f"pred_{a}"]).mean() if len(sub) else float("nan")
        rec["occlusion"] = (sub["true_occluded"] == sub["pred_occluded"]).mean() if len(sub) else float("nan")
        err = (sub["pred_distance_m"] - sub["true_distance_m"]).abs() if "pred_distance_m" in sub else None
        rec["distance_mae_m"] = err.mean() if err is not None and len(sub) else float("nan")
        out[name] = rec
    return pd.DataFrame(out).T


def confusion(df: pd.DataFrame, attribute: str, mask: np.ndarray | None = None) -> pd.DataFrame:
    sub = df if mask is None else df[mask]
    pred = sub[f"pred_{attribute}"].astype(object).where(sub["detected"].astype(bool), "not detected")
    return pd.crosstab(sub[f"true_{attribute}"], pred, rownames=["truth"], colnames=["described"])


def _md(table: pd.DataFrame, floatfmt: str = "{:.2f}") -> str:
    cols = [str(c) for c in table.columns]
    lines = ["| " + " | ".join([table.index.name or ""] + cols) + " |",
             "|" + "---|" * (len(cols) + 1)]
    for idx, row in table.iterrows():
        cells = [str(int(v)) if col == "frames" else floatfmt.format(v) if isinstance(v, float) else str(v)
                 for col, v in zip(cols, row.tolist(), strict=True)]
        lines.append("| " + " | ".join([str(idx)] + cells) + " |")
    return "\n".join(lines)


def write_report(df: pd.DataFrame, out_dir: Path) -> str:
    """Write per-frame CSV, accuracy and confusion tables (CSV) and return the markdown summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    df.to_csv(out_dir / "vision_eval_frames.csv", index=False)
    acc = accuracy_table(df)
    acc.index.name = "stratum"
    acc.to_csv(out_dir / "vision_eval_accuracy.csv")
    parts = [f"Frames: {len(df)} (seeded), ages balanced, camera distance 5-30 m, "
             f"{int(df['true_occluder'].sum())} with a parked car on the line of sight "
             f"({int(df['true_occluded'].sum())} actually occluded, "
             f"{int((~df['true_visible']).sum())} fully hidden).",
             "", "Accuracy by stratum (a missed pedestrian counts as wrong):", "", _md(acc)]
    s = stratum(df)
    for a in ATTRIBUTES + ("occluded",):
        for name, mask in (("unoccluded", s != "occluded"), ("occluded", s == "occluded")):
            if a == "occluded" and name == "occluded":
                continue
            m = None if a == "occluded" else mask
            c = confusion(df, a, m)
            tag = "all frames" if a == "occluded" else name
            c.to_csv(out_dir / f"confusion_{a}_{tag.replace(' ', '_')}.csv")
            parts += ["", f"Confusion: {a} ({tag}); rows = truth, columns = description", "", _md(c, "{:.0f}")]
    text = "\n".join(parts) + "\n"
    (out_dir / "vision_eval.md").write_text(text)
    return text
