"""The reasoning layer's sub-commands through the real entry point."""

from __future__ import annotations

import httpx
import pytest
import respx

from vpi_sumo.cli import main
from vpi_sumo.reasoning.cli import options_from_config, replay


@pytest.mark.parametrize("method", ["zero_shot", "few_shot"])
def test_replay_pie_prints_decision_vs_label(method, capsys):
    assert main(["replay-pie", "--method", method]) == 0
    out = capsys.readouterr().out
    for name in ("yielding_child", "non_yielding_senior"):
        assert name in out
    assert "accuracy" in out
    if method == "few_shot":
        assert "leave-one-out" in out


def test_replay_few_shot_never_has_an_exemplar_in_its_own_prompt():
    captured: list[list[str]] = []

    def handler(request: httpx.Request) -> httpx.Response:
        import json

        msgs = json.loads(request.content)["messages"]
        captured.append([m["content"] for m in msgs])
        answer = "VISUAL_ANALYSIS: a\nKINEMATIC_ANALYSIS: b\nDECISION: Yielding\nREASON: c\nAGE_GROUP: Adult"
        return httpx.Response(200, json={"choices": [{"finish_reason": "stop", "message": {"content": answer}}]})

    with respx.mock:
        respx.post("http://r.test/v1/chat/completions").mock(side_effect=handler)
        rows = replay("few_shot", "openai", {"server": {"base_url": "http://r.test/v1", "retries": 0}})
    assert len(rows) == len(captured) == 6
    for row, contents in zip(rows, captured, strict=True):
        scene = contents[-1]
        samples = contents[1:-1]
        assert len(samples) == 10  # five exemplar pairs
        assert all(scene.split("Kinematic data:")[1] not in s for s in samples), row["exemplar"]


def test_replay_reads_server_and_options_from_a_config(tmp_path):
    cfg = tmp_path / "exp.toml"
    cfg.write_text('[methods]\nrun = ["fs"]\n[methods.fs]\nreasoner = "few_shot"\n[methods.fs.options]\n'
                   'kinematic_rate_hz = 5.0\n[servers.reasoning]\nbase_url = "http://x.test/v1"\n'
                   'cache_dir = "cache"\n')
    opts = options_from_config(cfg, "few_shot")
    assert opts["kinematic_rate_hz"] == 5.0
    assert opts["server"]["base_url"] == "http://x.test/v1"
    assert opts["server"]["cache_dir"] == str(tmp_path / "cache")


def test_bad_config_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[methods\n")
    assert main(["replay-pie", "--config", str(bad)]) == 2
    assert "bad.toml" in capsys.readouterr().err
    assert main(["replay-pie", "--config", str(tmp_path / "missing.toml")]) == 2


def test_bench_reasoning_prints_rates(capsys):
    assert main(["bench-reasoning", "--n", "30"]) == 0
    out = capsys.readouterr().out
    assert out.count("decisions/s") == 4 and "target 500/s" in out
    assert main(["bench-reasoning", "--n", "0"]) == 2


def test_build_exemplars_round_trip(tmp_path, capsys):
    import shutil
    from pathlib import Path

    src = Path("/work/shared/pie-exemplars")
    if not src.is_dir():
        pytest.skip("the published PIE exemplar folder is not on this machine")
    out = tmp_path / "ex"
    assert main(["build-exemplars", str(src), "--out", str(out)]) == 0
    from vpi_sumo.reasoning.exemplars import default_exemplars_dir

    for name in ("yielding_child", "non_yielding_adult"):
        assert (out / name / "kinematics.json").read_text() == \
            (default_exemplars_dir() / name / "kinematics.json").read_text()
    shutil.rmtree(out)
    assert main(["build-exemplars", str(tmp_path)]) == 2
