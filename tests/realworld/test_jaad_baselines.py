"""The supervised baselines on JAAD (``realworld/baselines.py``: sim -> real and JAAD-trained by grouped CV)
and ``vpi-sumo calibrate`` (``realworld/calibrate.py``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from jaad_builders import make_track, make_video

import vpi_sumo.cli as top
from vpi_sumo.baselines.models import make_model
from vpi_sumo.baselines.synthetic import synthetic_dataset
from vpi_sumo.errors import InputError
from vpi_sumo.realworld.adapters import KinematicAdapter, labelled_windows
from vpi_sumo.realworld.baselines import (
    jaad_model_config,
    run_baselines,
    subsample,
    window_steps,
)
from vpi_sumo.realworld.calibrate import columns, design, fit_prior
from vpi_sumo.realworld.ceilings import folds
from vpi_sumo.realworld.evaluate import parse_methods, prepare
from vpi_sumo.realworld.methods import BASELINE_METHODS, JAAD_METHODS, SIM_METHODS
from vpi_sumo.realworld.protocol import ProtocolConfig, build_samples
from vpi_sumo.reasoning.evidence import VISUAL_WEIGHTS
from vpi_sumo.reasoning.priors import load_prior, prior_record, write_prior
from vpi_sumo.registry import REASONERS, make

TINY = {"lstm": {"hidden": 4, "layers": 1, "epochs": 3, "threads": 1},
        "capformer": {"d_model": 8, "heads": 2, "layers": 1, "ff": 16, "head_hidden": 4, "epochs": 3,
                      "threads": 1}}
TINY_TOML = ("[lstm]\nhidden = 4\nlayers = 1\nepochs = 3\nthreads = 1\n"
             "[capformer]\nd_model = 8\nheads = 2\nlayers = 1\nff = 16\nhead_hidden = 4\nepochs = 3\n"
             "threads = 1\n")


def toy_videos(n_videos: int = 8) -> list:
    """Per video one crosser (walking toward the camera axis, tagged walking / crossing) and one non-crosser
    (standing still beside the road)."""
    n = 140
    videos = []
    for v in range(n_videos):
        x0 = 1410.0 - 6.0 * np.arange(n) + 7.0 * v
        walker = np.column_stack([x0, np.full(n, 440.0), x0 + 100.0, np.full(n, 640.0)])
        crosser = make_track(range(n), boxes=walker, crossing=1, crossing_point=120, ped_id=f"{v}_1_1b",
                             tags={"action": ["walking"] * n, "look": ["looking"] * n,
                                   "cross": ["not-crossing"] * 90 + ["crossing"] * (n - 90)})
        still = np.tile([1700.0 - 9.0 * v, 430.0, 1790.0 - 9.0 * v, 630.0], (n, 1))
        waiter = make_track(range(n), boxes=still, crossing=0, ped_id=f"{v}_1_2b")
        videos.append(make_video([crosser, waiter], n, video_id=f"video_{9100 + v:04d}"))
    return videos


def test_methods_and_aliases() -> None:
    assert parse_methods("svm,zero_shot") == ("svm_sim", "svm_jaad", "zero_shot")
    assert parse_methods("capformer_jaad,capformer") == ("capformer_jaad", "capformer_sim")
    assert set(BASELINE_METHODS) == set(SIM_METHODS) | set(JAAD_METHODS) and len(BASELINE_METHODS) == 6
    with pytest.raises(InputError, match="svm_real"):
        parse_methods("svm_real")


def test_subsample_is_one_seeded_window_per_pedestrian_capped() -> None:
    peds = [(f"v{i % 7}", f"p{i % 7}") for i in range(70)]  # 7 pedestrians, 10 windows each
    idx = np.arange(70)
    a = subsample(idx, peds, 20, seed=3)
    assert len(a) == 7 and np.all(np.diff(a) > 0) and len({peds[i] for i in a}) == 7
    assert np.array_equal(a, subsample(idx, peds, 20, seed=3))
    assert not np.array_equal(a, subsample(idx, peds, 20, seed=4))
    b = subsample(idx, peds, 4, seed=3)
    assert len(b) == 4 and len({peds[i] for i in b}) == 4
    assert set(subsample(idx[:30:3], peds, 20, seed=0)) <= set(idx[:30:3].tolist())
    assert np.array_equal(subsample(idx, peds, 0, seed=0), idx)


def test_jaad_trained_baselines_are_scored_out_of_fold() -> None:
    samples = build_samples(toy_videos(), "beh", ProtocolConfig())
    windows = labelled_windows(samples, KinematicAdapter())
    y = np.array([int(w.intent == "non_yielding") for w in windows])
    videos = [w.video_id for w in windows]
    splits = folds(y, videos, 4, seed=0)
    out = run_baselines((), {}, JAAD_METHODS, [w.buffer for w in windows], [""] * len(windows), y,
                        [(w.video_id, w.ped_id) for w in windows], splits, {}, overrides=TINY, max_train=10,
                        seed=0)
    # the signal is trivially separable: the SVM, trained on the other videos only, gets every window right
    assert np.array_equal(out["svm_jaad"].prediction, y)
    for name, res in out.items():
        assert len(res.fit_info) == 4 and sum(f["n_test"] for f in res.fit_info) == len(y)
        for f, (train, test) in zip(res.fit_info, splits, strict=True):
            peds = len({(videos[i], windows[i].ped_id) for i in train})
            expected = len(train) if name == "svm_jaad" else min(10, peds)
            assert f["n_train_windows"] == expected and f["n_test"] == len(test)
            assert not {videos[i] for i in train} & {videos[i] for i in test}
        assert np.isfinite(res.score).all() and set(np.unique(res.prediction)) <= {0, 1}


def test_the_jaad_trained_networks_see_the_windows_own_states() -> None:
    samples = build_samples(toy_videos(2), "beh", ProtocolConfig())
    buffers = [w.buffer for w in labelled_windows(samples, KinematicAdapter())]
    assert {len(b) for b in buffers} == {16} and abs(buffers[0].dt - 1 / 30) < 1e-9
    assert window_steps(buffers, 0.1) == 6  # frames 0, 3, ..., 15
    assert window_steps(buffers, 1 / 30) == 16
    cap = jaad_model_config("capformer", {}, buffers)
    assert cap == {"steps": 6, "threads": 1}
    # the user's overrides win; the SVM has no sequence
    assert jaad_model_config("lstm", {"lstm": {"steps": 40, "hidden": 4}}, buffers) == \
        {"steps": 40, "hidden": 4, "threads": 1}
    assert jaad_model_config("svm", {}, buffers) == {}
    net = make_model("capformer", {**TINY["capformer"], **cap})
    seqs = net.sequences(buffers[:3])
    assert seqs.shape == (3, 6, 9) and len(np.unique(seqs[0], axis=0)) > 1  # no repeated padding rows


def test_parallel_jobs_give_the_numbers_of_one_process(tmp_path: Path) -> None:
    samples = build_samples(toy_videos(), "beh", ProtocolConfig())
    windows = labelled_windows(samples, KinematicAdapter())
    buffers = [w.buffer for w in windows]
    y = np.array([int(w.intent == "non_yielding") for w in windows])
    peds = [(w.video_id, w.ped_id) for w in windows]
    splits = folds(y, [w.video_id for w in windows], 3, seed=0)
    _save_tiny_sim_models(tmp_path)
    from vpi_sumo.realworld.baselines import load_sim_models

    models = load_sim_models(["svm", "lstm", "capformer"], tmp_path / "models")
    keys = [w.scenario_id for w in windows]
    runs = [run_baselines(SIM_METHODS, models, JAAD_METHODS, buffers, keys, y, peds, splits, {}, overrides=TINY,
                          max_train=10, seed=0, workers=workers) for workers in (1, 2)]
    for method in BASELINE_METHODS:
        one, two = runs[0][method], runs[1][method]
        assert np.array_equal(one.prediction, two.prediction), method
        assert np.array_equal(one.score, two.score), method
        assert [f["n_train_windows"] for f in one.fit_info] == [f["n_train_windows"] for f in two.fit_info]
    assert len(runs[1]["capformer_jaad"].fit_info) == 3 and np.isfinite(runs[1]["capformer_sim"].score).all()


def _save_tiny_sim_models(folder: Path) -> None:
    data = synthetic_dataset(24, seed=1)
    buffers = [s.buffer for s in data]
    labels = np.array([int(s.intent == "non_yielding") for s in data])
    for name in ("svm", "lstm", "capformer"):
        model = make_model(name, TINY.get(name))
        model.fit(buffers, labels)
        model.save(folder / "models" / f"{name}.npz")
    (folder / "models" / "metrics.json").write_text("{}")


def test_both_forms_reach_summary_csv_on_the_mini_fixture(mini: Path, tmp_path: Path,
                                                          capsys: pytest.CaptureFixture) -> None:
    _save_tiny_sim_models(tmp_path / "train")
    (tmp_path / "tiny.toml").write_text(TINY_TOML)
    out = tmp_path / "out"
    assert top.main(["realworld", "jaad", "--data", str(mini), "--out", str(out), "--quiet", "--cv-folds", "2",
                     "--methods", "svm,lstm,capformer,majority", "--sim-models", str(tmp_path / "train"),
                     "--model-config", str(tmp_path / "tiny.toml")]) == 0
    summary = pd.read_csv(out / "summary.csv")
    head = summary[summary["age_group"] == "all"]
    for method in BASELINE_METHODS:
        for sub, n in (("beh", 22), ("all", 33)):
            row = head[(head["method"] == method) & (head["subset"] == sub)]
            assert len(row) == 1 and int(row["n"].iloc[0]) == n, (method, sub)
    rows = pd.read_csv(out / "samples.csv")
    sim = rows[rows["method"] == "svm_sim"]
    # one model, the same buffer: a window scores the same in JAAD_beh and JAAD_all
    beh = sim[sim["subset"] == "beh"].set_index(["video", "pedestrian", "frame"])["score"]
    every = sim[sim["subset"] == "all"].set_index(["video", "pedestrian", "frame"])["score"]
    assert np.allclose(beh, every.loc[beh.index]) and beh.nunique() > 1
    info = json.loads((out / "run.json").read_text())
    assert info["settings"]["sim_models"] == str(tmp_path / "train")
    assert "capformer_jaad/all" in info["rules_chosen_per_fold"]


def test_sim_rows_are_skipped_with_a_note_without_models(mini: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out"
    assert top.main(["realworld", "jaad", "--data", str(mini), "--out", str(out), "--quiet", "--subset", "beh",
                     "--cv-folds", "2", "--methods", "svm,majority"]) == 0
    assert "skipped svm_sim: no --sim-models folder" in capsys.readouterr().out
    assert set(pd.read_csv(out / "summary.csv")["method"]) == {"svm_jaad", "majority"}
    assert json.loads((out / "run.json").read_text())["rules_chosen_per_fold"]["skipped"]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert top.main(["realworld", "jaad", "--data", str(mini), "--out", str(out), "--quiet", "--subset", "beh",
                     "--methods", "svm_sim", "--sim-models", str(empty)]) == 2
    assert "svm.npz: model file not found" in capsys.readouterr().err


def test_fitted_prior_maps_back_to_the_regression(tmp_path: Path) -> None:
    samples = build_samples(toy_videos(6), "beh", ProtocolConfig())
    prepared = prepare(samples, "window", KinematicAdapter(), "full")
    x = design(prepared.inputs)
    y = np.array([s.crossing for s in samples])
    fitted = fit_prior(x, y)
    coef = np.array([fitted["coefficients"].get(c, 0.0) for c in columns()])
    assert "vis:posture=walking" in fitted["coefficients"] and fitted["coefficients"]["vis:posture=walking"] > 0
    assert fitted["threshold"] == -fitted["intercept"]
    path = write_prior(tmp_path / "fit.json", prior_record(
        name="fit", **{k: fitted[k] for k in ("kinematic_terms", "visual_weights", "stopped_after_moving_weight",
                                              "threshold")}))
    reasoner = make(REASONERS, "reasoner", "zero_shot", {"prior_file": str(path)})
    for inp, row in zip(prepared.inputs, x, strict=True):
        d = reasoner.decide(inp)
        # the reasoner's score is the regression's linear predictor without the intercept
        assert d.extras["score"] == pytest.approx(float(row @ coef), abs=2e-3)


def test_calibrate_on_the_mini_fixture_writes_a_valid_prior(mini: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "p" / "mini_v1.json"
    assert top.main(["calibrate", "--data", str(mini), "--out", str(out), "--cv-folds", "2", "--quiet"]) == 0
    assert "cross-validated by video (2 folds)" in capsys.readouterr().out
    prior = load_prior(out)
    rec = prior.record
    assert rec["format_version"] == 1 and rec["name"] == "mini_v1" and rec["created"]
    assert rec["source"]["videos"] == 2 and rec["source"]["fit_windows"] == 22
    assert rec["source"]["command"] == f"vpi-sumo calibrate --data JAAD-mini --out {out} --cv-folds 2"
    metrics = rec["cv"]["metrics"]
    assert set(metrics) == {"vision_only", "kinematics_only", "zero_shot", "few_shot"}
    assert metrics["zero_shot"]["beh"]["before"]["n"] == 22 and metrics["zero_shot"]["all"]["after"]["n"] == 33
    # the fixture's two pedestrians differ in their tags: the fit moved visual weights off the built-ins
    moved = [f"{c}={v}" for c, t in VISUAL_WEIGHTS.items() for v, w in t.items() if prior.visual[c][v] != w]
    assert moved and not set(moved) & set(rec["not_fitted"])
    assert prior.threshold == rec["threshold"] == -rec["fit"]["intercept"]
    make(REASONERS, "reasoner", "few_shot", {"prior_file": str(out)})  # loads
    assert top.main(["calibrate", "--data", str(mini), "--out", str(tmp_path / "p.txt")]) == 2
