"""SUMO run options: a ``.sumocfg`` file for users and the equivalent argument list for ``libsumo.start``.

Both come from one table (:func:`sumo_options`), so a sweep run in-process and a user opening the written
config in ``sumo-gui`` see the same simulation. Options the method relies on:

- ``step-length`` 0.05 s: the paper's 20 Hz loop (Delta t in Sec. 3.1);
- ``step-method.ballistic``: braking distances match v^2 / 2a (the tiers of Table 2 are distances);
- ``collision.check-junctions``: vehicle-pedestrian collisions on crossings are only detected with it;
- ``pedestrian.model striping`` with ``pedestrian.striping.dawdling 0``: pedestrians walk at exactly their
  scripted speed (the datasets draw 2-4 m/s) instead of a +-20 % jitter;
- ``seed``: every episode is reproducible from its seed;
- ``no-step-log``; ``no-warnings`` on request (warnings stay visible by default).
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

from vpi_sumo.errors import InputError

# SUMO option names are lower-case words joined by '.', '-' or '_' (e.g. "pedestrian.striping.dawdling").
_OPTION_NAME = re.compile(r"^[a-z][a-z0-9_.-]*$")

# Section of the written .sumocfg per option (SUMO ignores the grouping; it is for the reader).
_SECTIONS: dict[str, str] = {
    "net-file": "input", "route-files": "input", "additional-files": "input",
    "begin": "time", "end": "time", "step-length": "time",
    "step-method.ballistic": "processing", "collision.check-junctions": "processing",
    "pedestrian.model": "processing", "pedestrian.striping.dawdling": "processing",
    "seed": "random_number",
    "no-step-log": "report", "no-warnings": "report",
}
_SECTION_ORDER: tuple[str, ...] = ("input", "time", "processing", "random_number", "report")


def _check_files(net_file: Path, route_files: Sequence[Path], additional_files: Sequence[Path]) -> None:
    if not Path(net_file).is_file():
        raise InputError(f"{net_file}: network file not found")
    for kind, files in (("route", route_files), ("additional", additional_files)):
        for file in files:
            if not Path(file).is_file():
                raise InputError(f"{file}: {kind} file not found")


def _format_number(value: float) -> str:
    return repr(float(value)) if not float(value).is_integer() else f"{float(value):.1f}"


def sumo_options(*, step_length: float = 0.05, seed: int = 0, end: float | None = None,
                 no_warnings: bool = False, extra: dict[str, str] | None = None) -> dict[str, str]:
    """The project's run options (without input files) as ``{option name: value}``; ``extra`` overrides."""
    if not (isinstance(step_length, int | float) and 0 < step_length <= 1.0):
        raise InputError(f"step_length: must be in (0, 1] s, got {step_length!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed: must be a non-negative integer, got {seed!r}")
    if end is not None and not (isinstance(end, int | float) and end > 0):
        raise InputError(f"end: must be a positive time in s, got {end!r}")
    options: dict[str, str] = {
        "begin": "0",
        "step-length": _format_number(step_length),
        "step-method.ballistic": "true",
        "collision.check-junctions": "true",
        "pedestrian.model": "striping",
        "pedestrian.striping.dawdling": "0",
        "seed": str(seed),
        "no-step-log": "true",
    }
    if end is not None:
        options["end"] = _format_number(end)
    if no_warnings:
        options["no-warnings"] = "true"
    for key, value in (extra or {}).items():
        name = str(key).lstrip("-")
        if not _OPTION_NAME.match(name) or name in ("net-file", "route-files", "additional-files"):
            raise InputError(f"extra.{key}: not a SUMO option name (or one set through the file arguments)")
        options[name] = str(value).lower() if isinstance(value, bool) else str(value)
    return options


def sumo_args(net_file: Path, route_files: Sequence[Path], additional_files: Sequence[Path] = (), *,
              step_length: float = 0.05, seed: int = 0, end: float | None = None, no_warnings: bool = False,
              extra: dict[str, str] | None = None, binary: str = "sumo") -> list[str]:
    """Command line for ``libsumo.start`` (or ``traci.start``) with the options of :func:`sumo_options`.

    Paths are made absolute so the result does not depend on the working directory.
    """
    _check_files(net_file, route_files, additional_files)
    args = [binary, "--net-file", str(Path(net_file).resolve())]
    if route_files:
        args += ["--route-files", ",".join(str(Path(f).resolve()) for f in route_files)]
    if additional_files:
        args += ["--additional-files", ",".join(str(Path(f).resolve()) for f in additional_files)]
    for name, value in sumo_options(step_length=step_length, seed=seed, end=end, no_warnings=no_warnings,
                                    extra=extra).items():
        args += [f"--{name}", value]
    return args


def _relative(file: Path, base: Path) -> str:
    """``file`` relative to ``base`` when they share a folder below the root, else absolute.

    SUMO resolves the paths in a .sumocfg from the file's own folder, so a run folder holding its config
    stays valid when the whole project is moved.
    """
    target, folder = Path(file).resolve(), base.resolve()
    try:
        common = Path(os.path.commonpath([target, folder]))
    except ValueError:  # another drive on Windows
        return str(target)
    if common == Path(common.anchor):
        return str(target)
    return os.path.relpath(target, folder)


def write_sumocfg(path: Path, net_file: Path, route_files: Sequence[Path],
                  additional_files: Sequence[Path] = (), *, step_length: float = 0.05, seed: int = 0,
                  end: float | None = None, no_warnings: bool = False,
                  extra: dict[str, str] | None = None) -> Path:
    """Write a ``.sumocfg`` running ``net_file`` with ``route_files`` under the project's options.

    File paths are written relative to the config's folder where possible. The file is written to a
    temporary name and renamed, so a failure leaves nothing half-written. Returns ``path``.
    """
    path = Path(path)
    _check_files(net_file, route_files, additional_files)
    base = path.parent if str(path.parent) else Path(".")
    options = {"net-file": _relative(net_file, base)}
    if route_files:
        options["route-files"] = ",".join(_relative(f, base) for f in route_files)
    if additional_files:
        options["additional-files"] = ",".join(_relative(f, base) for f in additional_files)
    options |= sumo_options(step_length=step_length, seed=seed, end=end, no_warnings=no_warnings, extra=extra)

    sections: dict[str, list[str]] = {}
    for name, value in options.items():
        section = _SECTIONS.get(name, "processing")
        sections.setdefault(section, []).append(f"        <{name} value={quoteattr(value)}/>")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             "<!-- vpi_sumo run configuration: open with `sumo -c` or `sumo-gui -c`. -->",
             "<configuration>"]
    for section in (*_SECTION_ORDER, *sorted(set(sections) - set(_SECTION_ORDER))):
        if section in sections:
            lines += [f"    <{section}>", *sections[section], f"    </{section}>"]
    lines.append("</configuration>")

    base.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", dir=base)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write("\n".join(lines) + "\n")
        Path(tmp_name).replace(path)
    finally:
        Path(tmp_name).unlink(missing_ok=True)
    return path
