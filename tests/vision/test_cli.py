from __future__ import annotations

import json
from pathlib import Path

import cv2
import httpx
import numpy as np
import respx

from vpi_sumo.cli import main
from vpi_sumo.records import PedestrianView, SceneSnapshot, VehicleView, VisualCues
from vpi_sumo.render.front import render_front

FIX = Path(__file__).parent / "fixtures"


def _frame(geo, tmp_path: Path) -> Path:
    ego = VehicleView("ego", "ego", 1.75, -40.0, 0.0)
    ped = PedestrianView("p", 8.5, -28.0, 1.7, 0.44, "senior", VisualCues(270.0, 180.0, "standing", "none", False))
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), render_front(geo, SceneSnapshot(0.0, ego, (), (ped,))))
    return path


def test_describe_builtin_prints_the_description(geo, tmp_path, capsys) -> None:
    assert main(["describe", str(_frame(geo, tmp_path))]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Pedestrians: 1\nLocation: right side of the road ahead")
    assert "Demographic: Senior" in out


def test_describe_bad_inputs_exit_2_with_one_line(tmp_path, capsys) -> None:
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((100, 200, 3), np.uint8))
    (tmp_path / "empty.png").write_bytes(b"")
    for path, msg in ((small, "wrong size 200x100"), (tmp_path / "empty.png", "empty image file"),
                      (tmp_path / "missing.png", "not found")):
        assert main(["describe", str(path)]) == 2
        err = capsys.readouterr().err.strip()
        assert msg in err and len(err.splitlines()) == 1
    bad_cfg = tmp_path / "bad.toml"
    bad_cfg.write_text("[servers.vision]\nmodel = 'x'\nmodle = 'typo'\n")
    assert main(["describe", str(small), "--describer", "openai", "--config", str(bad_cfg)]) == 2
    assert "servers.vision.modle" in capsys.readouterr().err


@respx.mock
def test_describe_openai_uses_servers_vision_from_the_config(tmp_path, capsys) -> None:
    cfg = tmp_path / "exp.toml"
    cfg.write_text('[servers.vision]\nbase_url = "http://vlm.test:9000/v1"\nmodel = "qwen3-vl"\n'
                   'temperature = 0.3\nmax_tokens = 200\n')
    route = respx.post("http://vlm.test:9000/v1/chat/completions").mock(
        return_value=httpx.Response(200, json=json.loads((FIX / "vllm_qwen3vl.json").read_text())))
    photo = tmp_path / "photo.jpg"
    cv2.imwrite(str(photo), np.random.default_rng(0).integers(0, 255, (300, 400, 3), dtype=np.uint8))
    assert main(["describe", str(photo), "--describer", "openai", "--config", str(cfg)]) == 0
    sent = json.loads(route.calls.last.request.content)
    assert (sent["model"], sent["temperature"], sent["max_tokens"]) == ("qwen3-vl", 0.3, 200)
    assert "Demographic: Senior" in capsys.readouterr().out
    route.mock(return_value=httpx.Response(500))
    assert main(["describe", str(photo), "--describer", "openai", "--config", str(cfg)]) == 1
    assert "(http_5xx)" in capsys.readouterr().err


def test_vision_eval_and_bench_commands(geo, tmp_path, capsys) -> None:
    out = tmp_path / "eval"
    assert main(["vision-eval", "--frames", "6", "--out", str(out), "--net", geo.source]) == 0
    printed = capsys.readouterr().out
    assert "Accuracy by stratum" in printed and "Confusion: age (unoccluded)" in printed
    assert (out / "vision_eval_frames.csv").read_text().count("\n") == 7
    assert (out / "confusion_age_unoccluded.csv").exists() and (out / "vision_eval.md").exists()
    assert main(["bench-vision", "--frames", "2", "--net", geo.source]) == 0
    assert "render   median" in capsys.readouterr().out
    assert main(["vision-eval", "--frames", "0", "--out", str(out)]) == 2
