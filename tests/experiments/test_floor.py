"""`vpi-sumo bench-reproduction`: the reproduction's SUMO-alone floor, stage by stage."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from vpi_sumo.cli import main
from vpi_sumo.experiments.floor import StageLoad, floor_seconds, format_floor, stage_loads


def _config(*reasoners: str) -> SimpleNamespace:
    return SimpleNamespace(methods=[SimpleNamespace(reasoner=r) for r in reasoners])


def test_stage_loads_follow_the_reproduction() -> None:
    configs = {"dataset1": _config("rule_based", "few_shot", "svm", "lstm"), "dataset2": _config("a", "b", "c"),
               "dataset3": _config("a"), "dataset3_no_pedestrian": _config("a", "b")}
    loads = stage_loads(configs, ("svm", "lstm", "capformer"), test_size=34)
    assert [(s.name, s.config, s.per_scenario, s.subset) for s in loads] == [
        ("train", "dataset1", 1, None), ("dataset1", "dataset1", 2, None),
        ("audit", "dataset1", 2, None),
        ("dataset1_supervised", "dataset1", 2, 34), ("dataset2", "dataset2", 3, None),
        ("dataset3", "dataset3", 1, None), ("dataset3_no_pedestrian", "dataset3_no_pedestrian", 2, None)]
    assert [s.name for s in stage_loads({"dataset2": _config("a")}, ("svm",), 0)] == ["dataset2"]


def test_floor_weights_each_scenario_by_its_episodes() -> None:
    times = [1.0, 2.0, 3.0, 6.0]
    assert floor_seconds(times, StageLoad("s", "c", 3), workers=2) == (12, 18.0)  # 12 s x 3 methods / 2 cores
    # a subset (the held-out split) at the mean scenario's time: 2 scenarios x 3 s x 2 methods / 1 core
    assert floor_seconds(times, StageLoad("s", "c", 2, subset=2), workers=1) == (4, 12.0)
    assert floor_seconds([], StageLoad("s", "c", 5), workers=2) == (0, 0.0)


def test_format_says_whether_the_target_is_below_the_floor() -> None:
    row = {"stage": "dataset3", "episodes": 1600, "sumo_alone_floor_s": 100.0, "floor_s": 100.0,
           "measured_s": 250.0}
    f = {"quick": False, "workers": 2, "repeats": 3, "stages": [row], "episodes": 1600,
         "sumo_alone_floor_s": 100.0, "floor_s": 130.0, "fits_s": 60.0, "measured_s": 300.0}
    text = format_floor(f)
    assert "2.50x" in text and "2.31x" in text and "below the floor" in text
    assert "above" not in text
    assert "1.20x the floor" in format_floor({**f, "floor_s": 100.0})


def test_cli_measures_the_quick_reproduction_against_a_finished_one(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    done = tmp_path / "repro"
    (done / "models").mkdir(parents=True)
    stages = [{"name": n, "wall_s": w} for n, w in (("train", 30.0), ("dataset1", 9.0), ("dataset3", 8.0))]
    (done / "reproduce.json").write_text(json.dumps({"wall_s": 80.0, "stages": stages}))
    (done / "models" / "metrics.json").write_text(json.dumps({"models": {"lstm": {"train_seconds": 4.0},
                                                                        "svm": {"train_seconds": 0.5}}}))
    out = tmp_path / "floor.json"
    args = ["bench-reproduction", "--quick", "--workers", "1", "--repeats", "2", "--against", str(done),
            "--json", str(out)]
    assert main(args) == 0
    f = json.loads(out.read_text())
    rows = {r["stage"]: r for r in f["stages"]}
    assert list(rows) == ["train", "dataset1", "audit", "dataset1_supervised", "dataset2", "dataset3",
                          "dataset3_no_pedestrian"]
    # the --quick counts: 20 / 18 / 16 scenarios; the audit runs each Dataset 1 scenario twice
    assert rows["train"]["episodes"] == 20 and rows["audit"]["episodes"] == 40
    assert rows["dataset3"]["episodes"] % 16 == 0 and rows["dataset2"]["episodes"] % 18 == 0
    assert all(r["sumo_alone_floor_s"] > 0 for r in rows.values())
    assert rows["train"]["floor_s"] == pytest.approx(rows["train"]["sumo_alone_floor_s"] + 4.5)
    assert rows["dataset3"]["measured_s"] == 8.0 and rows["audit"]["measured_s"] is None
    assert f["fits_s"] == 4.5 and f["measured_s"] == 80.0 and f["repeats"] == 2
    assert f["floor_s"] == pytest.approx(sum(r["floor_s"] for r in rows.values()))
    printed = capsys.readouterr().out
    assert "whole reproduction" in printed and "measured" in printed


def test_cli_refuses_a_folder_that_is_not_a_reproduction(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench-reproduction", "--quick", "--against", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "reproduce.json not found" in err[0]
    (tmp_path / "reproduce.json").write_text("{}")
    assert main(["bench-reproduction", "--quick", "--against", str(tmp_path)]) == 2
    assert "not a reproduce.json" in capsys.readouterr().err
    assert main(["bench-reproduction", "--quick", "--repeats", "0"]) == 2
    assert "--repeats" in capsys.readouterr().err
