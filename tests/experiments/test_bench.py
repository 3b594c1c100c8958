"""`vpi-sumo bench` on a few scenarios: its phases run the same episodes and its breakdown adds up."""

from __future__ import annotations

import json

import pytest

from vpi_sumo.cli import main
from vpi_sumo.experiments import bench
from vpi_sumo.experiments.bench import NO_VISION, bench_config, run_bench
from vpi_sumo.experiments.episode import STAGES


def test_bench_config_adds_the_no_vision_twin_of_the_method() -> None:
    config = bench_config(None, "few_shot", 3)
    assert [m.name for m in config.methods] == ["few_shot", "few_shot" + NO_VISION]
    assert config.methods[0].vision == "builtin" and config.methods[1].vision is None
    assert config.methods[1].reasoner == config.methods[0].reasoner
    assert len(config.scenarios) == 3 and config.output["trajectories"] is True  # the config's own outputs


def test_bench_rejects_a_method_the_config_lacks() -> None:
    with pytest.raises(Exception, match="--method: 'svm' is not a method"):
        bench_config(None, "svm", 3)


def test_bench_figures_add_up(capsys: pytest.CaptureFixture[str]) -> None:
    f = run_bench(episodes=3, workers=1, method="few_shot", repeats=1, cold=False)
    assert f["episodes"] == 3 and f["decisions"] >= 3  # every Dataset 3 scenario triggers at least once
    for key in ("sumo_alone_s", "loop_no_vision_s", "full_pipeline_s"):
        assert f[key] > 0
    assert f["ratio_full_warm"] == pytest.approx(f["full_pipeline_s"] / f["sumo_alone_s"])  # one repeat
    assert set(f["stage_s"]) == {*STAGES, "writing"}
    assert f["stage_s"]["render"] > 0 and f["stage_s"]["describe"] > 0 and f["stage_s"]["sumo"] > 0
    assert f["stage_s"]["perception"] > 0 and f["stage_s"]["control"] > 0 and f["stage_s"]["reason"] > 0
    # one worker: the stages of the full pipeline's episodes cannot exceed its wall time
    assert sum(f["stage_s"].values()) <= f["full_pipeline_s"] * 1.01
    assert len(f["peak_rss_mb_per_worker"]) == 1 and f["peak_rss_mb_per_worker"][0] > 50
    out = capsys.readouterr().out
    assert "(a) SUMO alone" in out and "render + describe per 1280x720 frame" in out and "targets:" in out


def test_ratios_are_medians_of_each_repeats_own_ratio(monkeypatch: pytest.MonkeyPatch) -> None:
    """A slow spell on one phase of one repeat moves the ratio of medians, not the median of ratios."""

    # the untimed warm-up of each phase, then (a), (b), (c) per repeat: the machine runs slow through repeat 2,
    # and then once more during (b) of repeat 3 (its ratio of medians would be 1.6)
    walls = iter([9.0, 9.0, 9.0, 1.0, 1.1, 2.0, 1.6, 1.76, 3.2, 1.0, 1.6, 2.0])
    real_phase = bench._phase

    def fake_phase(pool, n, phase, out_dir=None):  # noqa: ANN001, ANN202
        wall, results = real_phase(pool, n, phase, out_dir)
        return next(walls, wall), results

    monkeypatch.setattr(bench, "_phase", fake_phase)
    f = run_bench(episodes=1, workers=1, method="few_shot", repeats=3, cold=False)
    assert f["ratio_loop_no_vision"] == pytest.approx(1.1) and f["ratio_full_warm"] == pytest.approx(2.0)
    assert f["sumo_alone_s"] == 1.0 and f["full_pipeline_s"] == 2.0 and f["loop_no_vision_s"] == 1.6  # medians


def test_bench_cli_writes_json_including_the_cold_run(tmp_path) -> None:  # noqa: ANN001
    target = tmp_path / "bench.json"
    assert main(["bench", "--episodes", "2", "--workers", "1", "--repeats", "1", "--json", str(target)]) == 0
    f = json.loads(target.read_text())
    assert f["vpi_sumo_run_s"] > 0
    assert f["ratio_run_cold"] == pytest.approx(f["vpi_sumo_run_s"] / f["sumo_alone_around_cold_s"])
    assert f["sumo_alone_around_cold_s"] > 0 and len(f["walls_s"]["alone"]) == 1


def test_a_method_without_a_describer_claims_no_frame_target(capsys: pytest.CaptureFixture[str]) -> None:
    f = run_bench(episodes=2, workers=1, method="rule_based", repeats=1, cold=False)
    out = capsys.readouterr().out
    assert f["renders_frames"] is False and "this method renders no frame" in out and "6 ms" not in out


def test_the_package_bytecode_cache_is_written_and_cleared(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:  # noqa: ANN001
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_text("X = 1\n")
    (package / "sub" / "b.py").write_text("Y = 2\n")
    monkeypatch.setattr(bench, "PACKAGE_DIR", package)
    assert bench.package_bytecode() == []
    bench.compile_package()
    names = sorted(p.name.split(".")[0] for p in bench.package_bytecode())
    assert names == ["a", "b"]
    bench.clear_package_bytecode()
    assert bench.package_bytecode() == [] and (package / "a.py").is_file()
