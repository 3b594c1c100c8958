from __future__ import annotations

import numpy as np
import pytest

from vpi_sumo.errors import InputError
from vpi_sumo.records import PedestrianView, SceneSnapshot, VehicleView, VisualCues
from vpi_sumo.registry import DESCRIBERS, make
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import render_front
from vpi_sumo.vision.builtin import BuiltinDescriber
from vpi_sumo.vision.evaluation import accuracy_table, evaluate, stratum
from vpi_sumo.vision.images import read_image

EGO = VehicleView("ego", "ego", 1.75, -45.0, 0.0)
CAM = PinholeCamera.from_ego(EGO)


@pytest.fixture(scope="module")
def describer() -> BuiltinDescriber:
    return make(DESCRIBERS, "describer", "builtin")


def frame(geo, *peds: PedestrianView, vehicles: tuple[VehicleView, ...] = ()) -> np.ndarray:
    return render_front(geo, SceneSnapshot(0.0, EGO, vehicles, peds), CAM)


def person(x: float, z: float, age: str, h: float, **cues) -> PedestrianView:
    c = dict(body_heading_deg=270.0, gaze_heading_deg=180.0, posture="standing", gesture="none", phone=False)
    c.update(cues)
    return PedestrianView(f"p{x}{z}", x, CAM.y + z, h, 0.32 if age == "child" else 0.44, age,
                          VisualCues(**c), stooped=False)  # type: ignore[arg-type]


def test_empty_road(geo, describer) -> None:
    d = describer.describe(frame(geo))
    assert d.text == "Pedestrians: 0" and d.pedestrians == [] and d.demographic is None


def test_reads_distance_height_and_age_from_pixels(geo, describer) -> None:
    d = describer.describe(frame(geo, person(8.5, 10.0, "child", 1.25)))
    p = d.pedestrians[0]
    assert d.demographic == "child" and d.text.splitlines()[-1] == "Demographic: Child"
    assert p.distance_m == pytest.approx(10.0, rel=0.06) and p.height_m == pytest.approx(1.25, abs=0.08)
    assert p.lateral_m == pytest.approx(8.5 - CAM.x, abs=0.4)
    assert p.proximity.startswith("on the sidewalk") and not p.occluded
    assert d.text.splitlines()[1].startswith("Location: right side of the road ahead, ")


def test_nearest_first_with_several(geo, describer) -> None:
    d = describer.describe(frame(geo, person(8.5, 22.0, "adult", 1.8), person(-8.5, 9.0, "senior", 1.7)))
    assert d.pedestrian_count == 2 and d.text.splitlines()[1] == "Pedestrian 1:"
    assert [p.demographic for p in d.pedestrians] == ["senior", "adult"]
    assert d.pedestrians[0].lateral_m < 0 < d.pedestrians[1].lateral_m


def test_cues(geo, describer) -> None:
    p = describer.describe(frame(geo, person(7.5, 9.0, "adult", 1.75, gesture="raised_hand"))).pedestrians[0]
    assert p.gesture == "raised hand" and p.distraction == "none"
    p = describer.describe(frame(geo, person(7.5, 9.0, "adult", 1.75, phone=True, body_heading_deg=180.0)))
    assert p.pedestrians[0].distraction == "phone" and p.pedestrians[0].gaze == "down"
    p = describer.describe(frame(geo, person(8.5, 9.0, "adult", 1.75, gaze_heading_deg=0.0,
                                             body_heading_deg=0.0))).pedestrians[0]
    assert p.gaze == "away from the roadway" and p.orientation == "parallel to the roadway"


def test_a_parked_car_degrades_the_reading(geo, describer) -> None:
    car = VehicleView("pk", "parked", 5.25, CAM.y + 9.0, 0.0, height=1.3)
    p = person(8.5, 12.0, "adult", 1.8)
    d = describer.describe(frame(geo, p, vehicles=(car,)))
    assert d.pedestrian_count == 1
    occ = d.pedestrians[0]
    assert occ.occluded and "partly hidden behind a parked vehicle" in d.text
    clear = describer.describe(frame(geo, p)).pedestrians[0]
    assert occ.confidence < clear.confidence


def test_a_frame_filled_by_a_truck_is_still_a_frame(geo, describer) -> None:
    truck = VehicleView("t", "vehicle", 1.75, CAM.y + 9.0, 0.0, length=8.0, width=2.5, height=3.5,
                        color=(30, 30, 30))
    assert describer.describe(frame(geo, vehicles=(truck,))).text == "Pedestrians: 0"


def test_bad_images_are_input_errors(describer, tmp_path) -> None:
    with pytest.raises(InputError, match="wrong size 640x360"):
        describer.describe(np.zeros((360, 640, 3), np.uint8))
    with pytest.raises(InputError, match="empty"):
        describer.describe(np.zeros((0, 1280, 3), np.uint8))
    with pytest.raises(InputError, match="uint8"):
        describer.describe(np.zeros((720, 1280, 3), np.float32))
    noise = np.random.default_rng(0).integers(0, 256, (720, 1280, 3), dtype=np.uint8)
    with pytest.raises(InputError, match="flat-shaded"):
        describer.describe(noise)  # not a frame of the synthetic camera: refuse instead of guessing
    (tmp_path / "empty.png").write_bytes(b"")
    (tmp_path / "junk.png").write_bytes(b"not a png")
    for name, msg in (("missing.png", "not found"), ("empty.png", "empty"), ("junk.png", "not a readable")):
        with pytest.raises(InputError, match=msg):
            read_image(tmp_path / name)


def test_accuracy_floor_against_ground_truth(geo, describer) -> None:
    """Issue 3 floor: age accuracy >= 90 % for unoccluded pedestrians within 20 m (here on 90 frames)."""
    df = evaluate(describer, geo, n=90, seed=11)
    s = stratum(df)
    near = df[s == "unoccluded <= 20 m"]
    assert len(near) >= 20
    assert (near["true_age"] == near["pred_age"]).mean() >= 0.9
    acc = accuracy_table(df)
    assert acc.loc["unoccluded <= 20 m", "detected"] >= 0.95
    assert acc.loc["unoccluded <= 20 m", "distance_mae_m"] < 1.0
    # occlusion must cost something: the occluded stratum reads ages worse than the clear near one
    assert acc.loc["occluded", "age"] < acc.loc["unoccluded <= 20 m", "age"]
