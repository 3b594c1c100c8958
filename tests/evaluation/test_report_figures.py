from __future__ import annotations

import pandas as pd
import pytest
from episode_rows import DATASET3_ROWS, row, write_episodes
from evaluation_steps import drive

from vpi_sumo.cli import main
from vpi_sumo.evaluation.figures import build_figures
from vpi_sumo.evaluation.trajectory import trajectory_path

MIN_PNG_BYTES = 20_000  # a rendered figure with axes, text and data, not an empty canvas


def write_trajectories(results_dir) -> None:
    """Braking runs for the correctly classified non-yielding episodes (s3 of both methods, s4 rule-based)."""
    for sid, method, v in (("s3", "few_shot", 9.0), ("s3", "rule_based", 11.0), ("s4", "rule_based", 10.0)):
        speeds = [v] * 20 + [max(0.0, v - 0.5 * k) for k in range(1, 60)]
        steps = drive(speeds, (40.0, 0.5), trigger_at=10, decel=[0.0] * 20 + [9.81] * 59)
        path = trajectory_path(results_dir, sid, method)
        path.parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame([s.to_row() for s in steps]).to_csv(path, index=False)


def test_figures_written(tmp_path) -> None:
    write_episodes(tmp_path, DATASET3_ROWS)
    write_trajectories(tmp_path)
    made = build_figures(tmp_path)
    assert made["missing_trajectories"] == 0
    for name in ("fig5_min_ttc", "fig6_ttc_over_time"):
        path = made[name]
        assert path.parent == tmp_path / "figures"
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size > MIN_PNG_BYTES
    assert "alpha_sensitivity" not in made  # a single α per method and age


def test_missing_trajectories_are_counted_and_alpha_figure_drawn(tmp_path) -> None:
    rows = [row(f"c{i}", name, "non_yielding", "non_yielding", dataset="d2", age_group="child", alpha=a,
                min_ttc_s=1.0 + a, conflict=int(a < 1.2))
            for i in range(3) for name, a in (("few_shot", 1.4), ("few_shot_uniform", 1.0))]
    write_episodes(tmp_path, rows)
    made = build_figures(tmp_path)
    assert made["missing_trajectories"] == 6 and "fig6_ttc_over_time" not in made
    assert made["alpha_sensitivity"].stat().st_size > MIN_PNG_BYTES


def test_report_cli(tmp_path, capsys) -> None:
    write_episodes(tmp_path, DATASET3_ROWS)
    write_trajectories(tmp_path)
    assert main(["report", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "8 used, 1 excluded" in out and "fig6_ttc_over_time" in out
    assert (tmp_path / "tables" / "paper_comparison.csv").is_file()


@pytest.mark.parametrize("make_dir, message", [
    (lambda p: p / "absent", "results directory not found"),
    (lambda p: p, "episodes.csv not found"),
])
def test_report_cli_bad_dir_exits_2(tmp_path, capsys, make_dir, message) -> None:
    assert main(["report", str(make_dir(tmp_path))]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "tables").exists()


def test_report_cli_bad_paper_map(tmp_path, capsys) -> None:
    write_episodes(tmp_path, DATASET3_ROWS)
    assert main(["report", str(tmp_path), "--paper-map", "few_shot"]) == 2
    assert "--paper-map" in capsys.readouterr().err
