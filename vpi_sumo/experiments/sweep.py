"""The sweep runner: every scenario x method of a config, in N processes, into one results folder.

libsumo allows one simulation per process, so parallelism is processes (spawn). Each worker keeps one
`EpisodeRunner` (SUMO session, layout, method parts) and writes its own per-episode files (trajectory CSV,
frames); the parent is the one writer of ``episodes.csv`` and ``decisions.jsonl``, in task order, so the same
seed gives an identical ``episodes.csv`` whatever the worker count.

An exception inside one episode becomes a row with ``error`` filled; a worker process that dies (e.g. a crash in
SUMO) is replaced and its episode retried once, then recorded as an error. The rest of the sweep goes on.

A sweep survives being killed: ``sweep.json`` (the config's hash, the columns, the shard) is written when it
starts, and each finished episode is appended and flushed to ``episodes.partial.csv`` (its decisions to
``decisions.partial.jsonl``, before the row). ``resume=True`` runs only the (scenario, method) pairs not
recorded yet and writes the same ``episodes.csv`` as an uninterrupted run; a run holds a lock on ``sweep.json``
while it writes, so two runs never record into one folder at once. ``shard=Shard(k, n)`` runs the k-th of n slices
of the task list, by scenario; ``merge.py`` joins the shards' folders.
"""

from __future__ import annotations

import csv
import datetime as dt
import hashlib
import io
import json
import os
import platform
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from vpi_sumo.errors import InputError, ModelServerDown, VpiError
from vpi_sumo.evaluation.columns import EPISODE_COLUMNS
from vpi_sumo.experiments.config import ExperimentConfig
from vpi_sumo.files import check_out_dir
from vpi_sumo.records import STEP_COLUMNS, step_rows
from vpi_sumo.simulation.scenario import Scenario

STATE_FILE = "sweep.json"
PARTIAL_ROWS = "episodes.partial.csv"
PARTIAL_DECISIONS = "decisions.partial.jsonl"
#: the version of ``sweep.json``'s layout
STATE_FORMAT = 1
#: the per-episode file folders (``<scenario>__<method>...`` inside)
EPISODE_FOLDERS = ("trajectories", "frames", "animations")
EXECUTORS = ("local", "dask")
#: text columns of ``episodes.csv`` (the others are numbers, booleans as 0/1, or empty)
_TEXT_COLUMNS = frozenset({"scenario_id", "dataset", "method", "age_group", "intent", "ambiguity", "pred_intent",
                           "pred_age", "error", "behaviour", "ego_route", "intent_outcome", "reasoner",
                           "controller", "preset"})

Key = tuple[str, str]  # (scenario id, method)


@dataclass
class TaskResult:
    index: int
    row: dict[str, Any]
    decisions: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    n_steps: int = 0
    #: set when a model server's circuit breaker asked the run to stop (the episode is not counted as run)
    stopped: str = ""
    #: per-episode files carried back from a remote worker: path relative to the results folder -> bytes
    files: dict[str, bytes] = field(default_factory=dict)
    #: the episode's wall seconds by stage (``episode.STAGES``, plus ``writing``): ``vpi-sumo bench``
    timings: dict[str, float] = field(default_factory=dict)


@dataclass
class SweepSummary:
    out_dir: Path
    episodes: int
    errors: int
    wall_s: float
    rows: list[dict[str, Any]]
    #: episodes recorded by an earlier, interrupted run of the same folder (``resume``)
    resumed: int = 0
    #: reasoning decisions and conservative fallbacks by kind (``reasoning.log.fallback_summary``)
    fallbacks: dict[str, Any] = field(default_factory=dict)


class SweepStopped(VpiError):
    """The sweep stopped early on purpose (a model server is down and its config says stop); the episodes
    finished so far are kept in the folder and ``--resume`` continues it."""


@dataclass(frozen=True)
class Shard:
    """The k-th (1-based) of n deterministic, disjoint, covering slices of the task list, by scenario (one
    scenario's methods stay together): contiguous blocks of the scenario list, sizes differing by one at most."""

    k: int
    n: int

    @classmethod
    def parse(cls, text: str) -> Shard:
        """``"K/N"`` with 1 <= K <= N (a Slurm array's ``$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT``)."""
        head, sep, tail = str(text).strip().partition("/")
        try:
            k, n = int(head), int(tail)
        except ValueError:
            k = n = 0
        if not sep or not 1 <= k <= n:
            raise InputError(f"--shard: must be K/N with 1 <= K <= N (e.g. 2/4), got {text!r}")
        return cls(k, n)

    def select(self, scenarios: list[Scenario]) -> list[Scenario]:
        total = len(scenarios)
        return scenarios[(self.k - 1) * total // self.n: self.k * total // self.n]

    def __str__(self) -> str:
        return f"{self.k}/{self.n}"


# ----------------------------------------------------------------------------------------------------------
# worker side
# ----------------------------------------------------------------------------------------------------------
def run_task(runner: Any, task: tuple[int, Scenario, str, Path | None]) -> TaskResult:
    """One episode in a worker (the pool's job): its row, decisions and per-episode files."""
    index, scenario, method, out_dir = task
    start = time.perf_counter()
    try:
        cfg = runner.config
        out = runner.run(scenario, method, render_every=int(cfg.output["animation_every"]))
        written = time.perf_counter()
        if out_dir is not None:
            write_episode_files(out_dir, scenario.id, method, out, cfg)
        end = time.perf_counter()
        return TaskResult(index, out.row, out.decisions, end - start, out.n_steps,
                          timings={**out.timings, "writing": end - written})
    except ModelServerDown as exc:  # the run is to stop: this episode is incomplete, not an error row
        return TaskResult(index, {}, stopped=str(exc))
    except Exception as exc:  # one episode's failure never loses the sweep
        if os.environ.get("VPI_SUMO_DEBUG"):
            traceback.print_exc()
        return error_result(task, f"{type(exc).__name__}: {exc}")


def run_task_collect(runner: Any, task: tuple[int, Scenario, str, Path | None]) -> TaskResult:
    """``run_task`` on a worker that may not share the results folder's file system (a Dask worker): the
    per-episode files are written to a private temporary folder and carried back in ``TaskResult.files``."""
    index, scenario, method, _ = task
    with tempfile.TemporaryDirectory(prefix="vpi-sumo-episode-") as tmp:
        root = Path(tmp)
        make_folders(root, EPISODE_FOLDERS)
        result = run_task(runner, (index, scenario, method, root))
        result.files = {p.relative_to(root).as_posix(): p.read_bytes()
                        for p in sorted(root.rglob("*")) if p.is_file()}
    return result


def error_result(task: tuple[int, Scenario, str, Path | None], message: str) -> TaskResult:
    from vpi_sumo.experiments.episode import base_row  # noqa: PLC0415

    index, scenario, method, _ = task
    row = base_row(scenario, method)
    row["error"] = message.replace("\n", " ")[:500]
    return TaskResult(index, row)


def write_episode_files(out_dir: Path, scenario_id: str, method: str, out: Any, cfg: ExperimentConfig) -> None:
    stem = f"{scenario_id}__{method}"
    if cfg.output["trajectories"] and out.steps:
        path = out_dir / "trajectories" / f"{stem}.csv"
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(STEP_COLUMNS)
            writer.writerows(step_rows(out.steps))
    if out.frames:
        import cv2  # noqa: PLC0415

        for name, image in out.frames.items():
            cv2.imwrite(str(out_dir / "frames" / name), image)
    if out.animation:
        from vpi_sumo.render.animation import write_animation  # noqa: PLC0415

        fps = 20.0 / max(1, int(cfg.output["animation_every"]))
        write_animation(out.animation, out_dir / "animations" / f"{stem}.{cfg.output['animation_format']}", fps)


# ----------------------------------------------------------------------------------------------------------
# the folder's state: the config's hash, what is recorded
# ----------------------------------------------------------------------------------------------------------
def config_hash(config: ExperimentConfig) -> str:
    """SHA-256 of the resolved config as it decides the episodes: every section, the resolved scenarios and
    methods (after ``--methods`` / ``--limit``) and the network file's content (not its path, so shards may run
    from checkouts in different places)."""
    raw = {k: v for k, v in config.raw.items() if k not in ("scenarios", "methods")}
    raw["experiment"] = {k: v for k, v in raw.get("experiment", {}).items() if k != "network"}
    payload = {
        "config": raw,
        "scenarios": [s.to_json() for s in config.scenarios],
        "methods": [asdict(m) for m in config.methods],
        "network_sha256": hashlib.sha256(Path(config.network).read_bytes()).hexdigest(),
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()


def new_state(config: ExperimentConfig, digest: str, shard: Shard | None,
              scenarios: list[Scenario]) -> dict[str, Any]:
    """What ``sweep.json`` holds: enough to check a resume and to merge shards without the config."""
    return {
        "format": STATE_FORMAT,
        "config_hash": digest,
        "config_file": str(config.path) if config.path else None,
        "columns": list(EPISODE_COLUMNS),
        "shard": str(shard) if shard else None,
        "scenarios": [s.id for s in config.scenarios],
        "methods": [m.name for m in config.methods],
        "shard_scenarios": [s.id for s in scenarios],
        "ttc_scope": config.metrics["ttc_scope"],
        "started": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
    }


def read_state(folder: Path) -> dict[str, Any]:
    """``DIR/sweep.json``; a missing or malformed one is an InputError naming it."""
    path = folder / STATE_FILE
    if not path.is_file():
        raise InputError(f"{path}: not found (not a results folder of 'vpi-sumo run', or written by an older "
                         "version)")
    try:
        state = json.loads(path.read_text())
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            raise ValueError("unknown format")
        for key, kind in (("config_hash", str), ("columns", list), ("scenarios", list), ("methods", list),
                          ("shard_scenarios", list)):
            if not isinstance(state.get(key), kind):
                raise ValueError(f"no {key}")
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a sweep state file ({exc})") from None
    return state


def state_tasks(state: dict[str, Any]) -> list[Key]:
    """The (scenario, method) pairs of a folder described by ``state``, in task order."""
    return [(sid, m) for sid in state["shard_scenarios"] for m in state["methods"]]


@dataclass
class Recorded:
    """Episodes already recorded in a results folder: their ``episodes.csv`` rows (text, as in the file) and
    their decision records, by (scenario, method)."""

    rows: dict[Key, dict[str, str]] = field(default_factory=dict)
    decisions: dict[Key, list[dict[str, Any]]] = field(default_factory=dict)


def _complete_bytes(path: Path) -> bytes:
    """A file's bytes up to its last newline: a line cut by a kill mid-write is not a record."""
    data = path.read_bytes()
    return data[:data.rfind(b"\n") + 1]


def read_rows(path: Path) -> dict[Key, dict[str, str]]:
    """The rows of an ``episodes.csv`` or ``episodes.partial.csv`` by (scenario, method); a header other than
    the current columns is an InputError naming the file."""
    try:
        text = _complete_bytes(path).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader, None)
    if header != list(EPISODE_COLUMNS):
        raise InputError(f"{path}: header does not match the current columns of episodes.csv (written by another "
                         "version?); start again with --overwrite")
    rows: dict[Key, dict[str, str]] = {}
    for values in reader:
        if len(values) != len(EPISODE_COLUMNS):
            raise InputError(f"{path}: line {reader.line_num} has {len(values)} fields, not "
                             f"{len(EPISODE_COLUMNS)}")
        row = dict(zip(EPISODE_COLUMNS, values, strict=True))
        rows.setdefault((row["scenario_id"], row["method"]), row)
    return rows


def _read_decisions(folder: Path) -> dict[Key, list[dict[str, Any]]]:
    """Decision records by (scenario, method): ``decisions.jsonl`` of a finished run, then the per-episode
    batches of ``decisions.partial.jsonl`` (the last batch of an episode wins: an episode cut off before its row
    was written ran again)."""
    out: dict[Key, list[dict[str, Any]]] = {}
    for name, batched in (("decisions.jsonl", False), (PARTIAL_DECISIONS, True)):
        path = folder / name
        if not path.is_file():
            continue
        grouped: dict[Key, list[dict[str, Any]]] = {}
        try:
            lines = _complete_bytes(path).decode("utf-8").split("\n")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: cannot read ({exc})") from None
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                if batched:
                    grouped[(rec["scenario_id"], rec["method"])] = list(rec["decisions"])
                else:
                    grouped.setdefault((rec["scenario"], rec["method"]), []).append(rec)
            except (ValueError, KeyError, TypeError):
                raise InputError(f"{path}: line {number} is not a decision record") from None
        out.update(grouped)
    return out


def read_recorded(folder: Path) -> Recorded:
    """What a results folder already holds: a finished ``episodes.csv``, then ``episodes.partial.csv``."""
    recorded = Recorded()
    for name in ("episodes.csv", PARTIAL_ROWS):
        if (folder / name).is_file():
            recorded.rows.update(read_rows(folder / name))
    if recorded.rows:
        decisions = _read_decisions(folder)
        recorded.decisions = {k: decisions.get(k, []) for k in recorded.rows}
    return recorded


# ----------------------------------------------------------------------------------------------------------
# parent side
# ----------------------------------------------------------------------------------------------------------
def validate_methods(config: ExperimentConfig) -> None:
    """Instantiate every method once before anything runs: a bad option or a missing model file is an
    InputError now, not a failure in every episode."""
    from vpi_sumo.experiments.episode import MethodParts  # noqa: PLC0415

    for spec in config.methods:
        MethodParts.build(spec).close()


def place_scenarios(session: Any, config: ExperimentConfig, scenarios: list[Scenario] | None = None) -> None:
    """Place every scenario once with ``session``'s SUMO (geometry only, no episode): a crosswalk that misses the
    ego's path or a pedestrian that cannot be placed is an InputError before the sweep starts. The geometry
    stays in this process's cache for its episodes."""
    from vpi_sumo.simulation.network import load_layout  # noqa: PLC0415
    from vpi_sumo.simulation.sumocfg import sumo_args  # noqa: PLC0415
    from vpi_sumo.simulation.world import ROUTE_FILES, build_geometry  # noqa: PLC0415

    session.open(sumo_args(config.network, [ROUTE_FILES["ego"]], no_warnings=True))
    layout = load_layout(config.network)
    for sc in config.scenarios if scenarios is None else scenarios:
        build_geometry(session.sim, layout, sc, config.perception["corridor_half_width_m"])


def preflight(config: ExperimentConfig, scenarios: list[Scenario] | None = None) -> None:
    """``place_scenarios`` in this process, with a SUMO of its own."""
    from vpi_sumo.simulation.world import SumoSession  # noqa: PLC0415

    session = SumoSession()
    try:
        place_scenarios(session, config, scenarios)
    finally:
        session.close()


def preflight_job(runner: Any, scenarios: list[Scenario]) -> str:
    """The pool's pre-flight job: ``place_scenarios`` with the worker's own SUMO (the parent then needs no SUMO
    of its own, and the worker keeps the geometry for its episodes); the InputError's message, or ''."""
    try:
        place_scenarios(runner.session, runner.config, scenarios)
    except InputError as exc:
        return str(exc)
    return ""


def make_folders(out_dir: Path, subfolders: tuple[str, ...], what: str = "--out") -> None:
    """Create the results folder and its sub-folders; a failure is an InputError, not a traceback."""
    try:
        for sub in subfolders:
            (out_dir / sub).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{what}: cannot create {out_dir} ({exc.strerror or exc})") from None


def prepare_out_dir(out_dir: Path, overwrite: bool, *, resume: bool = False,
                    state: dict[str, Any] | None = None) -> Recorded:
    """Check the results folder before anything runs; with ``resume``, what it already holds.

    Without ``resume`` or ``overwrite``, a folder with results (finished or partial) is refused; with
    ``resume``, so is one whose results came from another config, another shard or another column layout."""
    check_out_dir(out_dir)
    finished = (out_dir / "episodes.csv").exists()
    partial = (out_dir / PARTIAL_ROWS).exists()
    if overwrite or not (finished or partial):
        return Recorded()
    if not resume:
        if partial:
            raise InputError(f"{out_dir}: holds partial results of an interrupted run ({PARTIAL_ROWS}); continue "
                             "it with --resume or start again with --overwrite")
        raise InputError(f"{out_dir}: already holds results (episodes.csv); choose another --out or --overwrite")
    found = read_state(out_dir)
    if state is not None:
        if found["config_hash"] != state["config_hash"]:
            raise InputError(f"{out_dir}: its results come from a different config (config hash "
                             f"{found['config_hash'][:12]} in {STATE_FILE}, this config "
                             f"{state['config_hash'][:12]}); use another --out, or --overwrite to start again")
        if found.get("shard") != state["shard"]:
            raise InputError(f"{out_dir}: its results are shard {found.get('shard') or 'none'}, not "
                             f"{state['shard'] or 'none'} (--shard); use the same --shard to resume")
    if found["columns"] != list(EPISODE_COLUMNS):
        raise InputError(f"{out_dir / STATE_FILE}: its columns differ from the current columns of episodes.csv "
                         "(written by another version?); start again with --overwrite")
    return read_recorded(out_dir)


def clear_results(out_dir: Path, keep: tuple[str, ...] = ()) -> None:
    """Remove the sweep-level files of an earlier run (``--overwrite``); per-episode files are overwritten."""
    for name in ("episodes.csv", "decisions.jsonl", "manifest.json", STATE_FILE, PARTIAL_ROWS, PARTIAL_DECISIONS):
        if name not in keep:
            (out_dir / name).unlink(missing_ok=True)


class _StateLock:
    """``sweep.json`` held open with an exclusive ``flock`` while a sweep writes into its folder, so a second
    run into the same folder (a requeued batch job whose first instance still runs) is refused instead of
    recording episodes twice. The kernel drops the lock when the process dies, however it dies."""

    def __init__(self, out_dir: Path) -> None:
        self.path = out_dir / STATE_FILE
        self._fh: Any = None

    def acquire(self) -> None:
        """Take the lock (creating the file if needed); an InputError if another process holds it."""
        import fcntl  # noqa: PLC0415

        if self._fh is not None:
            return
        fh = self.path.open("a+", encoding="utf-8")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise InputError(f"{self.path.parent}: another vpi-sumo run is writing into this folder right now; "
                             "wait for it to end (or stop it), then --resume") from None
        self._fh = fh

    def write(self, state: dict[str, Any]) -> None:
        self.acquire()
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(json.dumps(state, indent=2) + "\n")
        self._fh.flush()

    def release(self) -> None:
        if self._fh is not None:
            self._fh.close()  # closing the file drops the lock
            self._fh = None


def run_sweep(config: ExperimentConfig, out_dir: Path, *, workers: int = 1, overwrite: bool = False,
              resume: bool = False, shard: Shard | None = None, executor: str = "local",
              address: str | None = None, progress: bool = True, argv: list[str] | None = None) -> SweepSummary:
    """Run the folder's (scenario, method) tasks not recorded yet and write the results folder.

    Everything is checked (arguments, the folder, the methods, the placement of every scenario) before anything
    is written. Raises ``SweepStopped`` when a model server's breaker stopped the run (the folder can resume)."""
    from vpi_sumo.experiments.pool import check_workers  # noqa: PLC0415

    check_workers(workers)
    if resume and overwrite:
        raise InputError("--resume and --overwrite: give one of them, not both")
    check_executor(executor, address)
    scenarios = shard.select(config.scenarios) if shard else list(config.scenarios)
    digest = config_hash(config)
    state = new_state(config, digest, shard, scenarios)
    lock = _StateLock(out_dir)
    try:
        if lock.path.is_file():
            lock.acquire()
        recorded = prepare_out_dir(out_dir, overwrite, resume=resume, state=state)
        if recorded.rows:
            state["started"] = read_state(out_dir).get("started", state["started"])
        tasks = [(i, sc, m.name) for i, (sc, m) in enumerate((sc, m) for sc in scenarios for m in config.methods)]
        pending = [t for t in tasks if (t[1].id, t[2]) not in recorded.rows]
        subfolders = ("",) + EPISODE_FOLDERS[:2] + (("animations",) if config.output["animation_every"] else ())
        t0 = time.perf_counter()
        with open_executor(config, digest, executor, workers, address, len(pending)) as engine:
            # while the workers start: every method built once, then every scenario placed (in the workers);
            # both before anything is written
            validate_methods(config)
            engine.preflight(list({t[1].id: t[1] for t in pending}.values()))
            make_folders(out_dir, subfolders)
            if overwrite:
                clear_results(out_dir, keep=(STATE_FILE,))
            lock.write(state)
            new, stopped = _execute(out_dir, tasks, pending, engine.results, progress, len(tasks) - len(pending))
        wall = time.perf_counter() - t0
        return _finish(config, out_dir, state, tasks, recorded, new, stopped, workers, wall, executor, address,
                       argv)
    finally:
        lock.release()


def _finish(config: ExperimentConfig, out_dir: Path, state: dict[str, Any], tasks: list[tuple[int, Scenario, str]],
            recorded: Recorded, new: dict[Key, TaskResult], stopped: str, workers: int, wall: float,
            executor: str, address: str | None, argv: list[str] | None) -> SweepSummary:
    """The results files from the recorded and the new episodes (or, if the run stopped, only the manifest)."""
    digest = state["config_hash"]
    rows_text = {**recorded.rows, **{k: _text_row(r.row) for k, r in new.items()}}
    decisions = {**recorded.decisions, **{k: r.decisions for k, r in new.items()}}
    order = [(sc.id, method) for _, sc, method in tasks]
    fallbacks = _fallbacks(decisions.values())
    meta = {"shard": state["shard"], "config_hash": digest, "executor": executor, "address": address,
            "resumed_episodes": len(recorded.rows), "fallbacks": fallbacks}
    if stopped:
        done = [k for k in order if k in rows_text]
        write_manifest(out_dir, config, _parse_time(state["started"]), workers, wall, len(done),
                       sum(1 for k in done if rows_text[k]["error"]), argv, {**meta, "stopped": stopped})
        raise SweepStopped(stopped)
    write_results(out_dir, order, rows_text, decisions)
    (out_dir / PARTIAL_ROWS).unlink(missing_ok=True)
    (out_dir / PARTIAL_DECISIONS).unlink(missing_ok=True)
    errors = sum(1 for k in order if rows_text[k]["error"])
    write_manifest(out_dir, config, _parse_time(state["started"]), workers, wall, len(order), errors, argv, meta)
    rows = [new[k].row if k in new else _typed_row(rows_text[k]) for k in order]
    return SweepSummary(out_dir, len(rows), errors, wall, rows, len(recorded.rows), fallbacks)


def check_executor(executor: str, address: str | None) -> None:
    """``--executor`` / ``--address`` before anything runs (Dask installed, an address only with Dask)."""
    if executor not in EXECUTORS:
        raise InputError(f"--executor: must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if address is not None and executor != "dask":
        raise InputError("--address: only with --executor dask")
    if executor == "dask":
        from vpi_sumo.experiments.dask_executor import check_available  # noqa: PLC0415

        check_available()


Results = Callable[[list[tuple[int, Scenario, str, Path | None]]], Iterator[TaskResult]]


@dataclass
class Engine:
    """What ``open_executor`` gives the sweep: ``preflight(scenarios)`` (raises InputError), ``results(jobs)``."""

    preflight: Callable[[list[Scenario]], None]
    results: Results


def _pool_preflight(pool: Any) -> Callable[[list[Scenario]], None]:
    def check(scenarios: list[Scenario]) -> None:
        """The scenarios in contiguous parts, one per worker: the first failing scenario in order is reported,
        as a sequential pre-flight would."""
        size = -(-len(scenarios) // pool.size)
        parts = [scenarios[i:i + size] for i in range(0, len(scenarios), size)]
        for message in pool.map(preflight_job, parts):
            if message:
                raise InputError(message)
    return check


@contextmanager
def open_executor(config: ExperimentConfig, digest: str, executor: str, workers: int, address: str | None,
                  n_tasks: int) -> Iterator[Engine]:
    """The engine that runs the episodes, started before anything is written: the local pool (the pre-flight and
    the per-episode files in the workers) or Dask (pre-flight here; files carried back and written here)."""
    if n_tasks == 0:
        yield Engine(lambda scenarios: None, lambda jobs: iter(()))
        return
    engine: AbstractContextManager[Any]
    if executor == "dask":
        from vpi_sumo.experiments.dask_executor import DaskExecutor  # noqa: PLC0415

        engine = DaskExecutor(config, digest, workers, address)
        job: Callable[[Any, Any], TaskResult] = run_task_collect
    else:
        from vpi_sumo.experiments.pool import EpisodePool  # noqa: PLC0415

        engine = EpisodePool(config, min(workers, n_tasks))
        job = run_task
    with engine as pool:
        check = _pool_preflight(pool) if executor != "dask" else (lambda scenarios: preflight(config, scenarios))
        yield Engine(check, lambda jobs: (res for _, res in pool.imap(job, jobs, on_crash=error_result)))


def _execute(out_dir: Path, tasks: list[tuple[int, Scenario, str]], pending: list[tuple[int, Scenario, str]],
             results: Results, progress: bool, done: int) -> tuple[dict[Key, TaskResult], str]:
    """Run ``pending``, appending each finished episode to the partial files; ({key: result}, stop message)."""
    from tqdm import tqdm  # noqa: PLC0415

    new: dict[Key, TaskResult] = {}
    stopped = ""
    if not pending:
        return new, stopped
    rows_path, decisions_path = out_dir / PARTIAL_ROWS, out_dir / PARTIAL_DECISIONS
    fresh = not rows_path.exists()
    for path in (rows_path, decisions_path):  # drop a line cut by a kill mid-write before appending
        if path.exists():
            os.truncate(path, len(_complete_bytes(path)))
    bar = tqdm(total=len(tasks), initial=done, disable=not progress, unit="episode", file=sys.stderr,
               dynamic_ncols=True)
    mode = "w" if fresh else "a"
    with rows_path.open(mode, newline="", encoding="utf-8") as rows_fh, \
            decisions_path.open(mode, encoding="utf-8") as dec_fh:
        writer = csv.DictWriter(rows_fh, fieldnames=EPISODE_COLUMNS, extrasaction="ignore")
        if fresh:
            writer.writeheader()
            rows_fh.flush()
        jobs = [(index, sc, method, out_dir) for index, sc, method in pending]
        try:
            for res in results(jobs):
                if res.stopped:
                    stopped = res.stopped
                    break
                _, sc, method = tasks[res.index]
                for rel, data in res.files.items():
                    target = out_dir / rel
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_bytes(data)
                key = (sc.id, method)
                dec_fh.write(json.dumps({"scenario_id": sc.id, "method": method, "decisions": res.decisions},
                                        default=_json_default) + "\n")
                dec_fh.flush()
                writer.writerow(_text_row(res.row))
                rows_fh.flush()
                res.files = {}
                new[key] = res
                bar.update(1)
        except SweepStopped as exc:  # the engine itself gave up (e.g. a Dask cluster went away)
            stopped = str(exc)
        finally:
            bar.close()
    return new, stopped


def _text_row(row: dict[str, Any]) -> dict[str, str]:
    """A row as ``episodes.csv`` spells it (what the csv module writes and reads back): None is empty."""
    return {k: "" if row.get(k) is None else str(row.get(k)) for k in EPISODE_COLUMNS}


def _typed_row(row: dict[str, str]) -> dict[str, Any]:
    """A recorded row's numbers as numbers (empty: None), for ``SweepSummary.rows``; text columns stay text."""
    out: dict[str, Any] = {}
    for k, v in row.items():
        if k in _TEXT_COLUMNS:
            out[k] = v
        elif v == "":
            out[k] = None
        else:
            try:
                out[k] = int(v)
            except ValueError:
                try:
                    out[k] = float(v)
                except ValueError:
                    out[k] = v
    return out


def write_results(out_dir: Path, order: list[Key], rows: dict[Key, dict[str, Any]],
                  decisions: dict[Key, list[dict[str, Any]]]) -> None:
    """``episodes.csv`` and ``decisions.jsonl`` in task order (each written whole, then moved into place)."""
    write_rows(out_dir / "episodes.csv", [rows[k] for k in order])
    tmp = out_dir / "decisions.jsonl.tmp"
    with tmp.open("w", encoding="utf-8") as fh:
        for k in order:
            for rec in decisions.get(k, []):
                fh.write(json.dumps(rec, default=_json_default) + "\n")
    tmp.replace(out_dir / "decisions.jsonl")


def write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=EPISODE_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k, "") for k in EPISODE_COLUMNS})
    tmp.replace(path)


def copy_episode_files(source: Path, target: Path, stems: set[str], *, move: bool = False) -> int:
    """Copy (or move) the per-episode files of ``stems`` (``<scenario>__<method>``) from one results folder to
    another; returns how many."""
    count = 0
    for sub in EPISODE_FOLDERS:
        folder = source / sub
        if not folder.is_dir():
            continue
        for path in sorted(folder.iterdir()):
            if not path.is_file() or _stem_of(path.name) not in stems:
                continue
            (target / sub).mkdir(parents=True, exist_ok=True)
            (shutil.move if move else shutil.copy2)(path, target / sub / path.name)
            count += 1
    return count


def _stem_of(name: str) -> str:
    """``<scenario>__<method>`` of a per-episode file name (``...__trigger1_front.png``, ``....csv``)."""
    parts = name.split("__")
    if len(parts) < 2:
        return ""
    return f"{parts[0]}__{parts[1].split('.')[0]}"


def package_versions() -> dict[str, str]:
    out = {}
    for name in ("vpi_sumo", "eclipse-sumo", "libsumo", "sumolib", "numpy", "pandas", "opencv-python-headless",
                 "matplotlib", "httpx", "scikit-learn", "torch", "dask", "distributed"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


def write_manifest(out_dir: Path, config: ExperimentConfig, started: dt.datetime, workers: int, wall: float,
                   episodes: int, errors: int, argv: list[str] | None,
                   extra: dict[str, Any] | None = None) -> None:
    manifest = {
        "config_file": str(config.path) if config.path else None,
        "config": config.raw,
        "command": argv,
        "versions": package_versions(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "seeds": {"experiment": config.seed, "scenarios": {s.id: s.seed for s in config.scenarios}},
        "methods": [m.name for m in config.methods],
        "workers": workers,
        "episodes": episodes,
        "errors": errors,
        "started": started.isoformat(timespec="seconds"),
        "finished": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "wall_s": round(wall, 3),
        **(extra or {}),
    }
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=2, default=_json_default))


def _fallbacks(batches: Any) -> dict[str, Any]:
    from vpi_sumo.reasoning.log import fallback_summary  # noqa: PLC0415

    return fallback_summary(rec for batch in batches for rec in batch)


def _parse_time(text: str) -> dt.datetime:
    try:
        return dt.datetime.fromisoformat(text)
    except (TypeError, ValueError):
        return dt.datetime.now(dt.UTC)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if hasattr(obj, "__dataclass_fields__"):
        return asdict(obj)
    return str(obj)
