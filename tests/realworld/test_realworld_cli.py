"""End to end: ``vpi-sumo realworld jaad`` / ``jaad-cues`` on the two-video fixture, through the project's
own dispatcher."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

import vpi_sumo.cli as top
from vpi_sumo.realworld.evaluate import SAMPLE_COLUMNS
from vpi_sumo.realworld.methods import METHODS, SIM_METHODS


def test_jaad_benchmark_on_the_mini_fixture(mini: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out"
    args = ["realworld", "jaad", "--data", str(mini), "--out", str(out), "--quiet", "--cv-folds", "2"]
    assert top.main(args) == 0
    printed = capsys.readouterr().out
    assert "JAAD_beh: 22 windows of 2 pedestrians" in printed and "JAAD_all: 33 windows of 3" in printed
    rows = pd.read_csv(out / "samples.csv", keep_default_na=False)
    assert tuple(rows.columns) == SAMPLE_COLUMNS
    assert set(rows["method"]) == set(METHODS) - set(SIM_METHODS)  # no --sim-models: those are skipped
    assert "skipped svm_sim" in printed
    for (method, subset), part in rows.groupby(["method", "subset"]):
        assert len(part) == {"beh": 22, "all": 33}[subset], (method, subset)
    assert set(rows["truth"]) == {"yielding", "non_yielding"} and set(rows["prediction"]) <= set(rows["truth"])
    beh = rows[(rows["subset"] == "beh") & (rows["method"] == "few_shot")]
    assert (beh["truth"] == "non_yielding").sum() == 11  # the crosser of video_0328
    assert set(rows["age_group"]) == {"adult", "unknown"} and set(rows["tte"]) == set(range(30, 61, 3))
    scored = pd.to_numeric(rows.loc[rows["method"] == "zero_shot", "score"])
    assert scored.notna().all()  # the built-in reasoner logs its score
    summary = pd.read_csv(out / "summary.csv")
    for col in ("accuracy", "balanced_accuracy", "precision", "recall", "f1", "auc"):
        vals = summary[col].dropna()
        assert ((vals >= 0) & (vals <= 1)).all(), col
    ok = summary.dropna(subset=["accuracy_lo"])
    assert ((ok["accuracy_lo"] <= ok["accuracy"]) & (ok["accuracy"] <= ok["accuracy_hi"])).all()
    allrow = summary[(summary["method"] == "majority") & (summary["subset"] == "all")
                     & (summary["age_group"] == "all")].iloc[0]
    assert allrow["n"] == 33 and allrow["n_pos"] == 11 and allrow["n_pedestrians"] == 3
    info = json.loads((out / "run.json").read_text())
    assert info["split"] == "dev" and info["videos"] == 2 and info["counts"]["all"]["windows"] == 33


def test_one_window_per_pedestrian_and_a_method_subset(mini: Path, tmp_path: Path) -> None:
    out = tmp_path / "one"
    assert top.main(["realworld", "jaad", "--data", str(mini), "--out", str(out), "--quiet", "--windows", "one",
                     "--methods", "kinematics_only,rule_based", "--subset", "beh"]) == 0
    rows = pd.read_csv(out / "samples.csv")
    assert set(rows["method"]) == {"kinematics_only", "rule_based"} and set(rows["subset"]) == {"beh"}
    assert len(rows) == 4


def test_test_split_is_refused_without_the_flag(mini_copy: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    (mini_copy / "split_ids" / "all_videos" / "test.txt").write_text("video_0999\n")
    args = ["realworld", "jaad", "--data", str(mini_copy), "--out", str(tmp_path / "o"), "--quiet"]
    assert top.main(args + ["--split", "test"]) == 2
    assert "held-out" in capsys.readouterr().err
    assert top.main(args + ["--split", "test", "--allow-test"]) == 2  # allowed, but its annotations are absent
    assert "video_0999.xml: file not found" in capsys.readouterr().err
    (mini_copy / "split_ids" / "all_videos" / "test.txt").write_text("video_0328\n")
    assert top.main(args) == 2  # a dev list overlapping the test list
    assert "both train/val and test" in capsys.readouterr().err


def test_bad_input_exits_2_naming_the_file(mini_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = mini_copy / "annotations" / "video_0181.xml"
    path.write_text(path.read_text()[:-400])
    assert top.main(["realworld", "jaad", "--data", str(mini_copy), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "video_0181.xml" in err and err.count("\n") == 1
    assert top.main(["realworld", "jaad", "--data", str(mini_copy), "--out", str(tmp_path / "o"),
                     "--methods", "few_shot,telepathy"]) == 2
    assert "telepathy" in capsys.readouterr().err


def test_a_bad_model_config_is_refused_before_any_video_is_read(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "bad.toml").write_text("[capformer]\nd_model = 7\nheads = 2\n")
    out = tmp_path / "out"
    args = ["realworld", "jaad", "--data", str(tmp_path / "no-such-folder"), "--out", str(out), "--quiet",
            "--methods", "capformer_jaad", "--model-config", str(tmp_path / "bad.toml")]
    assert top.main(args) == 2
    err = capsys.readouterr().err.strip()
    # the model config's error, not the missing data folder's: it is checked first
    assert err.count("\n") == 0 and "capformer.d_model: 7 is not divisible by heads=2" in err
    assert not out.exists()


def test_cues_command_on_the_fixture_reports_nobody(mini: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture) -> None:
    # the fixture's crosser has no crossing point and the other pedestrian is irrelevant: nobody to count
    assert top.main(["realworld", "jaad-cues", "--data", str(mini), "--out", str(tmp_path / "c.csv")]) == 2
    assert "cue table" in capsys.readouterr().err


def test_openai_backend_through_the_config(mini: Path, tmp_path: Path) -> None:
    # [servers.reasoning] reaches the model-backed reasoners (not the rule); a refused server is a recorded
    # conservative fallback per window, never a crash
    config = tmp_path / "exp.toml"
    config.write_text('[servers.reasoning]\nbase_url = "http://127.0.0.1:9/v1"\nmodel = "m"\nretries = 0\n'
                      "timeout_s = 1.0\n")
    out = tmp_path / "oa"
    assert top.main(["realworld", "jaad", "--data", str(mini), "--out", str(out), "--quiet", "--backend", "openai",
                     "--config", str(config), "--methods", "zero_shot,rule_based", "--subset", "beh"]) == 0
    rows = pd.read_csv(out / "samples.csv", keep_default_na=False)
    zs = rows[rows["method"] == "zero_shot"]
    assert (zs["fallback"] == 1).all() and (zs["prediction"] == "non_yielding").all()
    assert zs["fallback_reason"].str.contains("127.0.0.1:9").all()
    assert (rows.loc[rows["method"] == "rule_based", "fallback"] == 0).all()
