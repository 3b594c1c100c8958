"""The six real-world few-shot exemplars (PIE dataset, one per intent x age group; paper Sec. 3.2).

On disk (top-level ``exemplars/`` of the project, see exemplars/README.md), one folder per exemplar:
``kinematics.json`` (the project's kinematic JSON, dt = 0.1, converted from the published 10 fps log by
``convert_pie_log``), ``description.txt`` (the scene in the describer's text format), ``annotation.txt`` (the
four-section answer), ``frame.jpg`` / ``frame_boxed.jpg``; ``labels.csv`` lists intent and age group.
"""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from vpi_sumo.errors import InputError
from vpi_sumo.records import AgeGroup, Intent

PIE_DT = 0.1  # the published logs are every third frame of 30 fps video
PIE_COLUMNS = ("frame", "veh_x", "veh_y", "veh_vx", "veh_vy", "ped_x", "ped_y", "ped_vx", "ped_vy", "distance")

_INTENT = {"yielding": "yielding", "non-yielding": "non_yielding", "non_yielding": "non_yielding"}
_AGE = {"child": "child", "adult": "adult", "senior": "senior"}


def default_exemplars_dir() -> Path:
    """The project's ``exemplars/`` folder (next to the package in a source checkout)."""
    return Path(__file__).resolve().parents[2] / "exemplars"


@dataclass(frozen=True)
class Exemplar:
    name: str
    intent: Intent
    age_group: AgeGroup
    description: str
    kinematics: dict[str, Any]
    annotation: str
    frame_path: Path

    @property
    def label_text(self) -> str:
        return "Yielding" if self.intent == "yielding" else "Non-Yielding"


def convert_pie_log(csv_path: Path) -> dict[str, Any]:
    """A published 10 fps PIE log -> the project's kinematic JSON (t from 0 s, dt = 0.1; the ``action`` column
    is not kinematics and is dropped; it is reflected in the written description instead)."""
    try:
        with open(csv_path, newline="") as fh:
            rows = list(csv.DictReader(fh))
        first = int(rows[0]["frame"])
        frames = []
        for row in rows:
            rec = {"t": round((int(row["frame"]) - first) * PIE_DT, 4)}
            rec.update({k: round(float(row[k]), 4) for k in PIE_COLUMNS[1:]})
            frames.append(rec)
    except (OSError, KeyError, ValueError, IndexError) as exc:
        raise InputError(f"{csv_path}: not a PIE exemplar log ({exc})") from None
    return {"dt": PIE_DT, "frames": frames}


def build_exemplars(source: Path, out: Path) -> list[str]:
    """Convert the published exemplar folders under ``source`` into ``out`` (kinematics + frames + labels).
    The hand-written ``description.txt`` and ``annotation.txt`` already in ``out`` are left as they are."""
    labels = source / "labels.csv"
    if not labels.is_file():
        raise InputError(f"{labels}: missing (expected the PIE exemplar labels)")
    out.mkdir(parents=True, exist_ok=True)
    names = []
    with open(labels, newline="") as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        name = row["exemplar"]
        src = source / name
        dst = out / name
        dst.mkdir(exist_ok=True)
        data = convert_pie_log(src / "kinematics.csv")
        (dst / "kinematics.json").write_text(json.dumps(data, indent=1) + "\n")
        for frame in ("frame.jpg", "frame_boxed.jpg"):
            if (src / frame).is_file():
                shutil.copyfile(src / frame, dst / frame)
        names.append(name)
    shutil.copyfile(labels, out / "labels.csv")
    return names


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise InputError(f"{path}: missing exemplar file")
    return path.read_text().strip()


@lru_cache(maxsize=8)
def _load(directory: str) -> tuple[Exemplar, ...]:
    root = Path(directory)
    labels = root / "labels.csv"
    if not labels.is_file():
        raise InputError(f"exemplars_dir: {labels} not found")
    with open(labels, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for row in rows:
        name = row.get("exemplar", "")
        intent = _INTENT.get(row.get("intent", "").strip().lower())
        age = _AGE.get(row.get("age_group", "").strip().lower())
        if not name or intent is None or age is None:
            raise InputError(f"{labels}: bad row {row}")
        folder = root / name
        try:
            kin = json.loads(_read_text(folder / "kinematics.json"))
        except json.JSONDecodeError as exc:
            raise InputError(f"{folder / 'kinematics.json'}: invalid JSON ({exc})") from None
        out.append(Exemplar(
            name=name, intent=intent, age_group=age,  # type: ignore[arg-type]
            description=_read_text(folder / "description.txt"), kinematics=kin,
            annotation=_read_text(folder / "annotation.txt"), frame_path=folder / "frame.jpg",
        ))
    return tuple(out)


def load_exemplars(directory: str | Path | None = None) -> tuple[Exemplar, ...]:
    """All exemplars in ``labels.csv`` order (cached per folder)."""
    return _load(str(Path(directory) if directory else default_exemplars_dir()))
