"""Bad input is one line naming the field or file, exit code 2, and nothing written.

Every case runs the real command line (``vpi_sumo.cli.main``) and checks three things: the exit code is 2,
stderr is a single ``vpi-sumo: error:`` line naming what is wrong, and nothing new exists afterwards in the test's
folder (no half-made results folder). A SUMO start during any of these cases fails the test: the error must come
before pre-flight and before any simulation.
"""

from __future__ import annotations

import struct
import time
import zlib
from pathlib import Path
from types import SimpleNamespace

import pytest

from vpi_sumo.cli import main
from vpi_sumo.errors import InputError

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / "experiments" / "smoke.toml"
SMOKE_SCENARIOS = REPO / "experiments" / "scenarios" / "smoke.json"
DATASET1 = REPO / "experiments" / "paper" / "dataset1.toml"


@pytest.fixture(autouse=True)
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Starting SUMO in this process fails the test (the bad input must be found first)."""
    from vpi_sumo.simulation import world

    def refuse(*_args: object, **_kw: object) -> None:
        raise AssertionError("a simulation was started before the bad input was reported")

    monkeypatch.setattr(world.SumoSession, "open", refuse)


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def fails_cleanly(argv: list[str], capsys: pytest.CaptureFixture[str], root: Path, *names: str) -> str:
    """Run the CLI; assert exit 2, one error line holding every one of ``names``, and nothing new under root."""
    before = tree(root)
    capsys.readouterr()
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    line = lines[0]
    assert line.startswith("vpi-sumo: error: "), line
    for name in names:
        assert name in line, (name, line)
    assert tree(root) == before, sorted(tree(root) - before)
    return line


def write_config(folder: Path, body: str, experiment: str = "") -> Path:
    """An experiment config in ``folder``: the smoke scenarios, ``body`` after them, ``experiment`` lines in
    ``[experiment]``."""
    path = folder / "exp.toml"
    path.write_text(f'[experiment]\nname = "bad"\n{experiment}[scenarios]\nfile = "{SMOKE_SCENARIOS}"\n{body}')
    return path


# ------------------------------------------------------------------------------------------------ networks


@pytest.mark.parametrize("content", ["", "<net><edge", '<?xml version="1.0"?>\n<routes></routes>\n'],
                         ids=["empty", "malformed", "not-a-4-arm-net"])
def test_a_bad_network_file_is_named_before_sumo_opens_it(tmp_path, capsys, content):
    (tmp_path / "my.net.xml").write_text(content)
    cfg = write_config(tmp_path, '[methods]\nrun = ["rule_based"]\n', experiment='network = "my.net.xml"\n')
    line = fails_cleanly(["run", str(cfg), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"],
                         capsys, tmp_path, "experiment.network", "my.net.xml")
    assert "Traceback" not in line
    fails_cleanly(["network", "info", str(tmp_path / "my.net.xml")], capsys, tmp_path, "my.net.xml")


# ------------------------------------------------------------------------------------------------ --out


def _out_cases() -> list[tuple[str, list[str], bool]]:
    """(name, argv with OUT for the output, output is a file)."""
    return [
        ("run", ["run", str(SMOKE), "--out", "OUT", "--workers", "1", "--quiet"], False),
        ("reproduce", ["reproduce", "--quick", "--out", "OUT", "--workers", "1", "--quiet"], False),
        ("scenarios", ["scenarios", str(SMOKE), "--out", "OUT/s.json"], True),
        ("sumocfg", ["sumocfg", str(SMOKE), "--scenario", "smoke-01", "--out", "OUT"], False),
        ("render", ["render", str(SMOKE), "--at", "1.0", "--out", "OUT/f.png"], True),
        ("audit", ["audit", str(SMOKE), "--out", "OUT", "--workers", "1"], False),
        ("bench-safety", ["bench-safety", "--out", "OUT", "--workers", "1"], False),
        ("train", ["train", str(DATASET1), "--out", "OUT", "--workers", "1"], False),
        ("bench-baselines", ["bench-baselines", "--json", "OUT/b.json"], True),
        ("compare", ["compare", "A", "B", "--out", "OUT/c.csv"], True),
        ("vision-eval", ["vision-eval", "--frames", "3", "--out", "OUT"], False),
        ("network build", ["network", "build", "--out", "OUT"], False),
        ("build-exemplars", ["build-exemplars", "nowhere", "--out", "OUT"], False),
        ("realworld jaad", ["realworld", "jaad", "--data", "nowhere", "--out", "OUT"], False),
        ("realworld jaad-cues", ["realworld", "jaad-cues", "--data", "nowhere", "--out", "OUT/c.csv"], True),
        ("calibrate", ["calibrate", "--data", "nowhere", "--out", "OUT/p.json"], True),
    ]


@pytest.mark.parametrize("where", ["proc", "under-a-file"])
@pytest.mark.parametrize(("name", "argv", "is_file"), _out_cases(), ids=[c[0] for c in _out_cases()])
def test_an_impossible_out_is_refused_before_anything_runs(tmp_path, capsys, where, name, argv, is_file):
    (tmp_path / "a-file").write_text("not a folder")
    out = "/proc/vpi-sumo-x" if where == "proc" else str(tmp_path / "a-file" / "sub")
    option = "--json" if name == "bench-baselines" else "--out"
    args = [a.replace("OUT", out) for a in argv]
    start = time.perf_counter()
    line = fails_cleanly(args, capsys, tmp_path, option, out.split("/sub")[0] if is_file else out)
    assert time.perf_counter() - start < 30  # refused up front, not after a run
    assert ("a-file is a file" in line) if where == "under-a-file" else ("cannot create or write" in line)
    assert not Path("/proc/vpi-sumo-x").exists()


def test_merge_refuses_an_impossible_out(tmp_path, capsys):
    (tmp_path / "a-file").write_text("")
    fails_cleanly(["merge", str(tmp_path / "a-file" / "m"), str(tmp_path / "s1")], capsys, tmp_path,
                  "OUT", "a-file is a file")


def test_run_refuses_an_out_that_is_a_regular_file(tmp_path, capsys):
    (tmp_path / "out").write_text("")
    fails_cleanly(["run", str(SMOKE), "--out", str(tmp_path / "out"), "--quiet"], capsys, tmp_path,
                  "--out", "exists and is not a folder")


def test_report_refuses_a_results_folder_it_cannot_write_into(tmp_path, capsys, monkeypatch):
    from vpi_sumo.evaluation import report, tables

    (tmp_path / "res").mkdir()
    (tmp_path / "res" / "tables").write_text("a file where the tables folder goes")
    # the episodes themselves are valid: only the output side is wrong (patched where they are read, and
    # imported first, so no module binds the patched function for good)
    for module in (tables, report):
        monkeypatch.setattr(module, "load_episodes", lambda _d: ([], []))
    fails_cleanly(["report", str(tmp_path / "res")], capsys, tmp_path, "DIR", "res/tables",
                  "exists and is not a folder")


def test_the_write_check_leaves_nothing_behind(tmp_path):
    from vpi_sumo.files import check_out_dir, check_out_file

    assert check_out_dir(tmp_path / "a" / "b" / "c") == tmp_path / "a" / "b" / "c"
    assert check_out_file(tmp_path / "x" / "f.png") == tmp_path / "x" / "f.png"
    assert tree(tmp_path) == set()
    (tmp_path / "kept").mkdir()
    check_out_dir(tmp_path / "kept")
    assert tree(tmp_path) == {"kept"}  # an existing folder is kept, its probe file removed
    with pytest.raises(InputError, match="is a folder, not a file"):
        check_out_file(tmp_path / "kept")


# ------------------------------------------------------------------------------------------------ describe


def png_header(width: int, height: int) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 16)) + chunk(
        b"IEND", b"")


def jpeg_header(width: int, height: int) -> bytes:
    app0 = b"\xff\xe0" + struct.pack(">H", 16) + b"JFIF\0\x01\x01\0\0\x01\0\x01\0\0"
    sof0 = b"\xff\xc0" + struct.pack(">HBHHB", 17, 8, height, width, 3) + b"\x01\x22\x00\x02\x11\x01\x03\x11\x01"
    return b"\xff\xd8" + app0 + sof0 + b"\xff\xd9"


@pytest.mark.parametrize(("name", "data", "size"), [
    ("huge.png", png_header(100_000, 100_000), "100000x100000"),
    ("huge.jpg", jpeg_header(60_000, 60_000), "60000x60000"),
    ("wide.png", png_header(20_000, 10), "20000x10"),
], ids=["png-100000x100000", "jpeg-60000x60000", "png-20000x10"])
def test_describe_refuses_a_huge_image_from_its_header_without_decoding(tmp_path, capsys, monkeypatch, name,
                                                                         data, size):
    import cv2

    def no_decode(*_a: object, **_k: object) -> None:
        raise AssertionError("the image was decoded")

    monkeypatch.setattr(cv2, "imdecode", no_decode)
    (tmp_path / name).write_bytes(data)
    line = fails_cleanly(["describe", str(tmp_path / name)], capsys, tmp_path, name, size)
    assert "8192 px a side" in line


def test_the_header_size_reader_agrees_with_the_decoder(tmp_path):
    import cv2
    import numpy as np

    from vpi_sumo.vision.images import MAX_IMAGE_SIDE, header_size, read_image

    image = np.zeros((72, 128, 3), np.uint8)
    for ext, params in ((".png", []), (".jpg", []), (".jpg", [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])):
        data = cv2.imencode(ext, image, params)[1].tobytes()
        assert header_size(data) == (128, 72)
        (tmp_path / f"f{ext}").write_bytes(data)
        assert read_image(tmp_path / f"f{ext}").shape == (72, 128, 3)
    assert header_size(png_header(MAX_IMAGE_SIDE, 1)) == (MAX_IMAGE_SIDE, 1)
    assert header_size(b"GIF89a....") is None
    assert header_size(b"\x89PNG\r\n\x1a\n") is None  # cut short


# ------------------------------------------------------------------------------------------------ numbers

SERVER = '[servers.reasoning]\nbase_url = "http://127.0.0.1:9/v1"\nmodel = "m"\n'

NUMERIC_CASES = [
    # (config body, the field the line must name)
    ('[methods]\nrun = ["few_shot"]\n' + SERVER + "timeout_s = nan\n", "servers.reasoning.timeout_s"),
    ('[methods]\nrun = ["vlm"]\n[methods.vlm]\nreasoner = "few_shot"\nvision = "openai"\n'
     '[servers.vision]\nbase_url = "http://127.0.0.1:9/v1"\nmodel = "m"\ntimeout_s = nan\n',
     "servers.vision.timeout_s"),
    ('[methods]\nrun = ["oracle"]\n[controller.tiered]\nalpha = {child = inf}\n', "controller.tiered.alpha.child"),
    ('[methods]\nrun = ["m"]\n[methods.m]\nreasoner = "oracle"\ncontroller_options = {alpha = {child = inf}}\n',
     "alpha.child"),
    ('[methods]\nrun = ["oracle"]\n[metrics]\nspeed_tolerance = nan\n', "metrics.speed_tolerance"),
    ('[methods]\nrun = ["oracle"]\n[metrics]\nconflict_ttc_s = inf\n', "metrics.conflict_ttc_s"),
    ('[methods]\nrun = ["oracle"]\n[metrics]\ntraversal_distance_m = nan\n', "metrics.traversal_distance_m"),
    ('[methods]\nrun = ["oracle"]\n[perception]\ntrigger_radius_m = nan\n', "perception.trigger_radius_m"),
    ('[methods]\nrun = ["oracle"]\n[perception]\ncorridor_half_width_m = inf\n',
     "perception.corridor_half_width_m"),
    ('[methods]\nrun = ["oracle"]\n[simulation]\nsumo_options = {"collision.mingap-factor" = nan}\n',
     "simulation.sumo_options.collision.mingap-factor"),
    ('[methods]\nrun = ["m"]\n[methods.m]\nreasoner = "oracle"\ndecision_interval_s = nan\n',
     "methods.m.decision_interval_s"),
    ('[methods]\nrun = ["m"]\n[methods.m]\nreasoner = "oracle"\naeb = {margin_s = inf}\n',
     "methods.m.aeb.margin_s"),
    ('[methods]\nrun = ["m"]\n[methods.m]\nreasoner = "few_shot"\noptions = {ambiguity_margin = nan}\n',
     "methods.m.options.ambiguity_margin"),
    ('[methods]\nrun = ["m"]\n[methods.m]\nreasoner = "zero_shot"\noptions = {kinematic_rate_hz = inf}\n',
     "methods.m.options.kinematic_rate_hz"),
    ('[methods]\nrun = ["m"]\n[methods.m]\nreasoner = "few_shot"\nvision = "builtin"\n'
     "vision_options = {min_flat_share = nan}\n", "methods.m.vision_options.min_flat_share"),
    ('[methods]\nrun = ["m"]\n[methods.m]\nreasoner = "oracle"\ncontroller_options = {away_speed_mps = nan}\n',
     "away_speed_mps"),
    ('[methods]\nrun = ["oracle"]\n[baselines.lstm]\nlr = nan\n', "baselines.lstm.lr"),
]


@pytest.mark.parametrize(("body", "field"), NUMERIC_CASES, ids=[c[1] for c in NUMERIC_CASES])
def test_nan_and_infinity_are_refused_naming_the_field(tmp_path, capsys, body, field):
    cfg = write_config(tmp_path, body)
    line = fails_cleanly(["run", str(cfg), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"],
                         capsys, tmp_path, field)
    assert "nan" in line or "inf" in line


def test_the_parts_check_their_own_numbers_outside_a_config():
    from vpi_sumo.baselines.models import make_model
    from vpi_sumo.control.controller import RuleBasedBrakeController, TieredController
    from vpi_sumo.evaluation.metrics import metrics_config

    nan, inf = float("nan"), float("inf")
    with pytest.raises(InputError, match=r"metrics\.speed_tolerance: must be a finite number >= 0, got nan"):
        metrics_config({"speed_tolerance": nan})
    with pytest.raises(InputError, match=r"metrics\.conflict_ttc_s: must be a finite number > 0, got inf"):
        metrics_config({"conflict_ttc_s": inf})
    assert metrics_config({"speed_tolerance": 0})["speed_tolerance"] == 0  # zero tolerance is allowed
    with pytest.raises(InputError, match=r"controller\.tiered\.alpha\.child"):
        TieredController({**TieredController.default_config(), "alpha": {"child": inf}})
    with pytest.raises(InputError, match=r"controller\.tiered\.away_speed_mps"):
        TieredController({**TieredController.default_config(), "away_speed_mps": nan})
    with pytest.raises(InputError, match=r"controller\.rule_brake\.rule_speed_mps"):
        RuleBasedBrakeController({**RuleBasedBrakeController.default_config(), "rule_speed_mps": nan})
    with pytest.raises(InputError, match=r"svm\.C: must be a finite number"):
        make_model("svm", {"C": inf}, where="svm")


# ------------------------------------------------------------------------------------------------ scenario ids


def test_the_duplicate_id_check_is_linear():
    from vpi_sumo.simulation.scenario import check_unique_ids

    many = [SimpleNamespace(id=f"s-{i:06d}") for i in range(200_000)]
    start = time.perf_counter()
    check_unique_ids(many, "scenarios")  # type: ignore[arg-type]
    assert time.perf_counter() - start < 5.0  # a pairwise check takes minutes here
    with pytest.raises(InputError, match="duplicate scenario id 's-000007'"):
        check_unique_ids([*many, SimpleNamespace(id="s-000007")], "scenarios")  # type: ignore[list-item]
