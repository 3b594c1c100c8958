"""The closed loop of one episode (paper Sec. 3): SUMO state -> perception -> (once per trigger) vision and
reasoning -> control -> SUMO, at a fixed step of 0.05 s.

Each step: read the ego and the pedestrian from SUMO; build s_t; check the trigger (Eq. 2); at a trigger render
the front camera (and top-down) frame, describe it if the method has a describer, export the trajectory buffer
and call the reasoner once; give the controller the perception-only `ControlInput`; apply its speed command;
advance the pedestrian's behaviour script; step SUMO. Nothing the reasoner or controller sees comes from
ground truth, except for the `oracle`, whose class asks for it.

With ``closed_loop=False`` the same episode runs with SUMO driving alone (no perception, trigger, reasoning or
control): the baseline of the speed benchmark.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vpi_sumo.control.aeb import EmergencyBrake
from vpi_sumo.control.base import ControlCommand, ControlInput, Controller
from vpi_sumo.control.controller import predicted_intent
from vpi_sumo.control.tiers import G, tier_bounds
from vpi_sumo.errors import ModelCallError
from vpi_sumo.evaluation import safety_metrics as sm
from vpi_sumo.evaluation.metrics import compute_episode_metrics
from vpi_sumo.evaluation.ttc import ttc_series
from vpi_sumo.experiments.config import ExperimentConfig, MethodSpec
from vpi_sumo.perception.relations import PathRelations, motion_class
from vpi_sumo.perception.state import StateEstimator, speed_toward_vehicle
from vpi_sumo.perception.trigger import TriggerState
from vpi_sumo.perception.visibility import Box, body_points, sensor_position, visible
from vpi_sumo.reasoning.base import EpisodeContext, GroundTruth, Reasoner, ReasonerInput
from vpi_sumo.reasoning.log import decision_record
from vpi_sumo.records import (
    Decision,
    Description,
    PedestrianView,
    SceneSnapshot,
    StateVector,
    StepRecord,
    TrajectoryBuffer,
)
from vpi_sumo.registry import CONTROLLERS, DESCRIBERS, REASONERS, make
from vpi_sumo.render.views import render_view
from vpi_sumo.simulation.behaviours import Behaviour, EgoSeen, PedMotion, make_behaviour
from vpi_sumo.simulation.cues import CueModel, sample_profile
from vpi_sumo.simulation.network import TownLayout, load_layout
from vpi_sumo.simulation.scenario import Scenario
from vpi_sumo.simulation.world import (
    EGO_LENGTH_M,
    EGO_WIDTH_M,
    PED_RADIUS_M,
    SHOULDER_RATIO,
    EpisodeWorld,
    SumoSession,
)
from vpi_sumo.vision.base import VisionDescriber

STRIDE_M = 1.4  # one gait cycle (two steps) per 1.4 m walked: drives the renderer's limb swing
TRACK_S = 3.0  # seconds of pedestrian track drawn in the top-down view
END_MARGIN_M = 5.0  # run on this far past the traversal window before ending
SLOWING_FRACTION = 0.7  # pedestrians see the ego as slowing for them below 70 % of its approach speed
REMOTE_SPOT = (-140.0, 8.5)  # west arm, north sidewalk, 140 m from the junction: the no-pedestrian baseline
#: where an episode's time goes: world set-up (SUMO load, geometry, actors), SUMO stepping, the pedestrian's
#: script and puppet, the closed loop's perception (state, visibility, trigger, path relations) and control
#: (controller, emergency-braking guard, the speed command), rendering, describing, reasoning, and the
#: end-of-episode log and metrics
STAGES: tuple[str, ...] = ("setup", "sumo", "pedestrian", "perception", "control", "render", "describe", "reason",
                           "metrics")


@dataclass
class MethodParts:
    """A method's instantiated parts (one per worker process, reused across episodes)."""

    spec: MethodSpec
    reasoner: Reasoner
    describer: VisionDescriber | None
    controller: Controller

    @classmethod
    def build(cls, spec: MethodSpec) -> MethodParts:
        reasoner = make(REASONERS, "reasoner", spec.reasoner, spec.reasoner_config, f"methods.{spec.name}.options")
        describer = None
        if spec.vision:
            describer = make(DESCRIBERS, "describer", spec.vision, spec.vision_config,
                             f"methods.{spec.name}.vision_options")
        controller = make(CONTROLLERS, "controller", spec.controller, spec.controller_config,
                          f"methods.{spec.name}.controller_options")
        return cls(spec, reasoner, describer, controller)

    def close(self) -> None:
        self.reasoner.close()
        if self.describer is not None:
            self.describer.close()


@dataclass
class EpisodeOutput:
    row: dict[str, Any]
    steps: list[StepRecord] = field(default_factory=list)
    decisions: list[dict[str, Any]] = field(default_factory=list)
    frames: dict[str, np.ndarray] = field(default_factory=dict)  # file name -> BGR image
    animation: list[np.ndarray] = field(default_factory=list)
    buffer: TrajectoryBuffer | None = None  # the trajectory buffer at the first trigger
    first_decision: Decision | None = None
    n_steps: int = 0
    snapshot: SceneSnapshot | None = None  # the scene at ``stop_at`` (``vpi-sumo render``)
    trigger_target: PedestrianView | None = None  # the target as drawn at the first trigger (``vpi-sumo audit``)
    #: wall seconds by stage (``STAGES``), for ``vpi-sumo bench``'s breakdown
    timings: dict[str, float] = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))


def base_row(sc: Scenario, method: str) -> dict[str, Any]:
    return {
        "scenario_id": sc.id, "dataset": sc.dataset, "method": method, "seed": sc.seed, "age_group": sc.age_group,
        "intent": sc.intent, "ambiguity": sc.ambiguity, "behaviour": sc.behaviour,
        "ego_speed_kmh": sc.ego_speed_kmh, "ped_speed_mps": sc.ped_speed_mps, "ego_route": sc.ego_route,
        "occluder": int(sc.occluder),
    }


class _Pedestrian:
    """The simulated target pedestrian: its behaviour script puppets the SUMO person. Part of the world, not of
    perception: the script sees the ego's true state, as a real pedestrian sees the car."""

    def __init__(self, world: EpisodeWorld, sc: Scenario, behaviour: Behaviour, dt: float,
                 corridor_half_width: float) -> None:
        g = world.geometry
        self._step_script = behaviour.step
        self._point_at = g.walk_path.point_at
        self._move = world.move_target
        self._conflict_s = g.conflict_s
        self._pass_s = g.conflict_s + corridor_half_width + EGO_LENGTH_M
        self._slowing_speed = SLOWING_FRACTION * sc.ego_speed_mps
        self._dt = dt
        self.walked = 0.0  # metres walked (drives the renderer's gait phase)
        self._prev_progress = 0.0
        self._last_xy: tuple[float, float] | None = None
        self.motion: PedMotion = self._step_script(EgoSeen(0.0, dt, math.inf, False))

    def step(self, t: float, ego_s: float, ego_speed: float) -> None:
        to_conflict = self._conflict_s - ego_s
        tta = to_conflict / ego_speed if to_conflict >= 0 and ego_speed >= 0.05 else math.inf
        self.motion = motion = self._step_script(EgoSeen(t, self._dt, tta, ego_s > self._pass_s,
                                                         ego_speed < self._slowing_speed))
        progress = motion.progress
        self.walked += abs(progress - self._prev_progress)
        self._prev_progress = progress
        xy = self._point_at(progress)
        if xy != self._last_xy:  # a standing pedestrian needs no new puppet command
            self._move(*xy)
            self._last_xy = xy


#: glibc ``mallopt`` parameters and the values set for an episode process (``keep_frame_memory``)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_B = 32 * 1024 * 1024  # glibc's upper limit on 64-bit
_TRIM_THRESHOLD_B = 256 * 1024 * 1024


@functools.cache
def keep_frame_memory() -> bool:
    """Let this process reuse the memory of freed frame-sized arrays instead of returning it to the kernel.

    Every decision allocates and frees a few 1280x720 images (the frame, the describer's channel planes and
    masks). glibc serves blocks this large with fresh ``mmap`` pages by default, and touching them again costs
    page faults at every frame: half the describer's time in a sweep. Raising the mmap and trim thresholds keeps
    them on the heap, reused. Linux/glibc only (a no-op elsewhere); it changes no result."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None)
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_B)
                    and libc.mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_B))
    except (OSError, AttributeError):
        return False


class EpisodeRunner:
    """Runs episodes in this process: one SUMO session, the network layout and the methods' parts, reused."""

    def __init__(self, config: ExperimentConfig, session: SumoSession | None = None) -> None:
        keep_frame_memory()
        self.config = config
        self.session = session or SumoSession()
        self.layout: TownLayout = load_layout(config.network)
        self._parts: dict[str, MethodParts] = {}

    def parts(self, method: str) -> MethodParts:
        if method not in self._parts:
            spec = next(m for m in self.config.methods if m.name == method)
            self._parts[method] = MethodParts.build(spec)
        return self._parts[method]

    def close(self) -> None:
        for p in self._parts.values():
            p.close()
        self._parts.clear()
        self.session.close()

    # ------------------------------------------------------------------------------------------------------
    def _world(self, sc: Scenario) -> EpisodeWorld:
        cfg = self.config
        world = EpisodeWorld(
            self.session, self.layout, sc, net_file=cfg.network, step_length=cfg.step_length,
            sumo_seed=sc.seed % 2**31, corridor_half_width=cfg.perception["corridor_half_width_m"],
            native_yielding=bool(cfg.simulation["native_yielding"]),
            extra_options={str(k): str(v) for k, v in cfg.simulation["sumo_options"].items()},
        )
        if not cfg.simulation["pedestrian"]:
            # the no-pedestrian baseline: the target stands far away on a side street and never interacts
            world.move_target(*REMOTE_SPOT)
        return world

    def run(self, sc: Scenario, method: str | None, *, closed_loop: bool = True, render_every: int = 0,
            stop_at: float | None = None) -> EpisodeOutput:
        """One episode. ``render_every`` > 0 keeps every k-th front frame for an animation; ``stop_at`` ends
        the episode at that time and keeps its scene in ``snapshot`` (used by ``vpi-sumo render``).

        The per-step work is what the closed loop needs now (s_t, the trigger, the controller); what only the
        logs need (TTC, corridor membership, the geometric collision check) is computed once, vectorised, when
        the episode ends.
        """
        cfg = self.config
        dt = cfg.step_length
        clock = time.perf_counter
        t_setup = clock()
        world = self._world(sc)
        g = world.geometry
        gap = sc.gap_s if sc.impact_fraction is None else g.impact_gap_s(sc.impact_fraction, sc.ped_speed_mps,
                                                                         EGO_WIDTH_M)
        behaviour = make_behaviour(sc.behaviour, g.marks, speed=sc.ped_speed_mps, age_group=sc.age_group,
                                   gap_s=gap, params=sc.behaviour_params, run_up_m=sc.run_up_m)
        cue_model = CueModel(sample_profile(sc.intent, sc.ambiguity, sc.age_group, sc.seed), sc.seed)
        ped = _Pedestrian(world, sc, behaviour, dt, cfg.perception["corridor_half_width_m"])
        out = EpisodeOutput(row=base_row(sc, method or "sumo_only"))
        loop = _ClosedLoop(self, world, sc, self.parts(method), cue_model, ped, out, render_every) \
            if (closed_loop and method) else None
        with_pedestrian = bool(cfg.simulation["pedestrian"])
        use_polygon = cfg.perception["is_junction"] == "polygon"
        anywhere = cfg.perception["trigger_zone"] == "route"  # mid-block cases: the trigger may fire anywhere
        in_polygon = self.layout.in_junction
        cx, cy = g.ego_path.point_at(g.conflict_s)
        radius2 = cfg.perception["trigger_radius_m"] ** 2
        window_m = float(cfg.metrics["traversal_distance_m"]) + END_MARGIN_M
        ego_start_s = g.ego_start_s
        max_t = cfg.max_duration_s
        ego_read, target_xy, sim_step = world.ego_read, world.target_xy, world.step
        traci_error = self.session.sim.TraCIException

        end_s: float | None = None  # ego arc length at which the episode may end
        t = round(world.time(), 6)
        timings = out.timings
        timings["setup"] = clock() - t_setup
        t_sumo = t_ped = t_loop = 0.0
        while True:
            try:
                ex, ey, ev, eh, lane, odo = ego_read()
            except traci_error:
                break  # the ego has left the network
            ego_s = ego_start_s + odo
            px, py = target_xy()
            in_junction = in_polygon(ex, ey) if use_polygon else lane[0] == ":"
            in_zone = in_junction or anywhere
            near_zone = in_zone and (ex - cx) ** 2 + (ey - cy) ** 2 < radius2
            # the traversal reference: the trigger (closed loop) or the ego's entry into the 15 m zone
            c0 = clock()
            reference = loop.step(t, ex, ey, ev, eh, odo, ego_s, px, py, in_junction, near_zone, in_zone) \
                if loop else near_zone
            c1 = clock()
            t_loop += c1 - c0
            if reference and end_s is None:
                end_s = ego_s + window_m
            if with_pedestrian:
                ped.step(t, ego_s, ev)
                if stop_at is not None and t >= stop_at - 1e-9:
                    out.snapshot = self._snapshot(world, sc, loop.est if loop else None, t, cue_model, ped,
                                                  loop.controller if loop else None)
                    break
            c2 = clock()
            t_ped += c2 - c1
            sim_step()
            t_sumo += clock() - c2
            out.n_steps += 1
            t = round(t + dt, 6)
            if (end_s is not None and ego_s > end_s) or t >= max_t:
                break
        c3 = clock()
        if loop is not None:
            loop.finish(world.sumo_collision)
        timings["metrics"] = clock() - c3
        # the loop's own time less what its decisions spent rendering, describing and reasoning
        timings["perception"] = (t_loop - timings["render"] - timings["describe"] - timings["reason"]
                                 - timings["control"])
        timings["sumo"], timings["pedestrian"] = t_sumo, t_ped
        return out

    # ------------------------------------------------------------------------------------------------------
    def target_view(self, world: EpisodeWorld, sc: Scenario, t: float, cue_model: CueModel, ped: _Pedestrian,
                    ego_xy: tuple[float, float]) -> PedestrianView:
        """The target pedestrian as the renderer draws it now: position, body, cues."""
        g = world.geometry
        px, py = world.target_xy()
        motion = ped.motion
        moving = abs(motion.speed) > 0.2
        heading = g.walk_path.heading_at(motion.progress)
        if not motion.facing_forward:
            heading = (heading + 180.0) % 360.0
        cues = cue_model.cues_at(t, self.config.step_length, moving=moving, motion_heading=heading,
                                 road_heading=g.road_heading, along_heading=g.along_heading, ped_xy=(px, py),
                                 ego_xy=ego_xy, phase=motion.phase)
        h = sc.resolved_height()
        return PedestrianView("ped_target", px, py, h, h * SHOULDER_RATIO, sc.age_group, cues,  # type: ignore[arg-type]
                              walk_phase=2 * math.pi * ped.walked / STRIDE_M, stooped=sc.stooped, cane=sc.cane)

    def _snapshot(self, world: EpisodeWorld, sc: Scenario, est: StateEstimator | None, t: float,
                  cue_model: CueModel, ped: _Pedestrian, controller: Controller | None) -> SceneSnapshot:
        g = world.geometry
        ego, vehicles = world.vehicles_view()
        target = self.target_view(world, sc, t, cue_model, ped, (ego.x, ego.y))
        n_track = int(TRACK_S / self.config.step_length)
        track = tuple((r[5], r[6]) for r in est.rows[-n_track:]) if est is not None else ()
        alpha = controller.alpha if controller is not None else 1.0
        perception = self.config.perception
        return SceneSnapshot(t=t, ego=ego, vehicles=vehicles, pedestrians=(target, *world.bystander_views(t)),
                             tracks={"ped_target": track}, ego_path=g.ego_path.as_tuples(),
                             path_half_width=perception["corridor_half_width_m"], alpha=alpha,
                             trigger_radius=perception["trigger_radius_m"], tier_radii=tier_bounds(alpha))

    def render(self, snap: SceneSnapshot, view: str) -> np.ndarray:
        return render_view(self.config.network, snap, view)


class _ClosedLoop:
    """Perception -> (at a trigger) vision and reasoning -> control, one ``step`` per simulation step."""

    def __init__(self, runner: EpisodeRunner, world: EpisodeWorld, sc: Scenario, parts: MethodParts,
                 cue_model: CueModel, ped: _Pedestrian, out: EpisodeOutput, render_every: int) -> None:
        cfg = runner.config
        perception = cfg.perception
        g = world.geometry
        self.runner, self.world, self.sc, self.parts = runner, world, sc, parts
        self.cue_model, self.ped, self.out, self.render_every = cue_model, ped, out, render_every
        self.dt = cfg.step_length
        self.est = StateEstimator(self.dt)
        self.trigger = TriggerState(radius=perception["trigger_radius_m"], max_triggers=perception["max_triggers"])
        self.controller = parts.controller
        self.controller.reset()
        half_w = perception["corridor_half_width_m"]
        self.relations = PathRelations(g.ego_path, g.conflict_s, g.safe_zones, half_w)
        self.toward_path = perception["rule_speed"] == "toward_path"
        self.radius = perception["trigger_radius_m"]
        self.pass_s = g.conflict_s + half_w + EGO_LENGTH_M  # the ego's rear is past the crossing
        spec = parts.spec
        self.continuous = spec.decision == "continuous"
        self.interval = spec.decision_interval_s
        self.aeb = EmergencyBrake(spec.aeb, G)
        # the perception track starts when the sensor first sees the pedestrian past the parked vehicles
        self.boxes = [Box(*v.centre(), v.heading_deg, v.length, v.width, v.height)
                      for v in g.static_vehicles] if perception["line_of_sight"] else []
        self.seen = not self.boxes
        self.track_start = 0
        self.track_start_t: float | None = None
        self.height = sc.resolved_height()
        self.log: list[tuple[Any, ...]] = []  # per step: ego speed, mode, tier, decel, in junction, trig, odo...
        self.zone_seen = False
        self.emergency = False
        self.last_cmd: float | None = None
        self.next_decision_t = math.inf  # continuous policy: when to ask the reasoner again
        self.last_class: str | None = None

    def step(self, t: float, ex: float, ey: float, ev: float, eh: float, odo: float, ego_s: float, px: float,
             py: float, in_junction: bool, near_zone: bool, in_zone: bool) -> bool:
        """One step of the loop; True when this step is the traversal reference (a trigger or the zone entry)."""
        row = self.est.update(t, ex, ey, ev, eh, px, py)
        if not self.seen:
            sensor = sensor_position(ex, ey, eh, EGO_LENGTH_M)
            points = body_points(px, py, self.height, self.height * SHOULDER_RATIO, sensor[:2])
            if visible(sensor, points, self.boxes):
                self.seen, self.track_start, self.track_start_t = True, len(self.est.rows) - 1, t
        d = row[9] if self.seen else math.inf  # a pedestrian not yet seen is not there for the method
        trigger = self.trigger
        triggered = trigger.check(d, in_zone)
        zone_entry = near_zone and not self.zone_seen
        self.zone_seen = self.zone_seen or zone_entry
        # continuous policy: the pedestrian stays a candidate after the first trigger while it is within the
        # trigger radius and the ego has not passed the crossing
        candidate = self.continuous and trigger.count > 0 and d < self.radius and ego_s < self.pass_s
        has_triggered = trigger.has_triggered
        rel = None
        if self.seen and (has_triggered or self.emergency or triggered or candidate
                          or (self.aeb.enabled and d <= self.aeb.range_m)):
            # the path relations: read after a trigger, in EMERGENCY, by the re-decision policy and the AEB
            rel = self.relations(px, py, row[7], row[8], ego_s)
        decision = snap = None
        ask = triggered
        if candidate and not triggered:
            motion = motion_class(rel)
            ask = t >= self.next_decision_t - 1e-9 or motion != self.last_class
            self.last_class = motion
        if ask:
            decision, snap = self._decide(t)
            self.next_decision_t = t + self.interval
            if rel is not None:
                self.last_class = motion_class(rel)
        offset = away_speed = toward = bumper = 0.0
        if rel is not None:
            offset, away_speed, toward = rel.offset, rel.away_zone, rel.toward_path
            bumper = speed_toward_vehicle(row)
            if not self.toward_path:
                toward = bumper
        c_control = time.perf_counter()
        alpha_before = self.controller.alpha
        cmd = self.controller.step(ControlInput(t, self.dt, ev, d, abs(offset), away_speed, toward, decision,
                                                has_triggered, rel, bumper))
        if cmd.resumed:
            trigger.reset()
        if self.aeb.check(t, rel, ev, d):
            # the guard overrides whatever the controller asked: full braking
            cmd = ControlCommand(mode="AEB", tier=4, decel=self.aeb.decel,
                                 speed_command=max(0.0, ev - self.aeb.decel * self.dt))
        self.emergency = cmd.mode != "AUTOPILOT"
        speed_cmd = cmd.speed_command
        if speed_cmd is not None or self.last_cmd is not None:
            self.world.command_ego(speed_cmd)
        self.last_cmd = speed_cmd
        self.out.timings["control"] += time.perf_counter() - c_control
        self.log.append((ev, cmd.mode, cmd.tier, cmd.decel, in_junction, triggered, odo, zone_entry, eh))
        if snap is not None and self.runner.config.output["frames"]:
            # the top-down view shows the tier rings of the alpha a braking decision sets
            alpha = self.controller.alpha if decision.intent == "non_yielding" else alpha_before
            top = dataclasses.replace(snap, alpha=alpha, tier_radii=tier_bounds(alpha))
            c0 = time.perf_counter()
            self.out.frames[f"{self._frame_stem()}_topdown.png"] = self.runner.render(top, "topdown")
            self.out.timings["render"] += time.perf_counter() - c0
        if self.render_every and self.out.n_steps % self.render_every == 0:
            c0 = time.perf_counter()
            self.out.animation.append(self.runner.render(self._snapshot(t), "front"))
            self.out.timings["render"] += time.perf_counter() - c0
        return triggered or zone_entry

    def _snapshot(self, t: float) -> SceneSnapshot:
        return self.runner._snapshot(self.world, self.sc, self.est, t, self.cue_model, self.ped, self.controller)

    def _frame_stem(self) -> str:
        return f"{self.sc.id}__{self.parts.spec.name}__trigger{len(self.out.decisions)}"

    def _decide(self, t: float) -> tuple[Decision, SceneSnapshot | None]:
        """The trigger: capture the frame, describe it, export the buffer, reason once."""
        out, parts, sc = self.out, self.parts, self.sc
        buffer = self.est.buffer(self.track_start)
        first = out.buffer is None
        if first:
            out.buffer = buffer
        reasoner = parts.reasoner
        save_frames = self.runner.config.output["frames"]
        snap = frame = None
        timings, clock = out.timings, time.perf_counter
        c0 = clock()
        if parts.describer is not None or reasoner.needs_frame or save_frames:
            snap = self._snapshot(t)
            frame = self.runner.render(snap, "front")
            if save_frames:
                out.frames[f"{sc.id}__{parts.spec.name}__trigger{len(out.decisions) + 1}_front.png"] = frame
        if first:  # what the target looks like at the first trigger (the audit reads it); one cue draw per step
            row = self.est.rows[-1]
            out.trigger_target = snap.pedestrians[0] if snap is not None else self.runner.target_view(
                self.world, sc, t, self.cue_model, self.ped, (row[1], row[2]))
        description: Description | None = None
        vision_error = None
        c1 = clock()
        timings["render"] += c1 - c0
        if parts.describer is not None and frame is not None:
            try:
                description = parts.describer.describe(frame)
            except ModelCallError as exc:
                vision_error = f"vision {exc.kind}: {exc}"
        c2 = clock()
        timings["describe"] += c2 - c1
        context = EpisodeContext(sc.id, parts.spec.name, sc.seed, t)
        truth = GroundTruth(sc.intent, sc.age_group) if reasoner.reads_ground_truth else None  # type: ignore[arg-type]
        inp = ReasonerInput(trajectory=buffer, context=context, frame=frame if reasoner.needs_frame else None,
                            description=description, ground_truth=truth, vision_error=vision_error)
        start = time.perf_counter()
        try:
            decision = reasoner.decide(inp)
        except ModelCallError as exc:
            decision = Decision.conservative(f"model call failed: {exc.kind}: {exc}")
        if not decision.latency_s:
            decision.latency_s = time.perf_counter() - start
        timings["reason"] += clock() - c2
        record = decision_record(decision, context, method=parts.spec.name, backend=parts.spec.backend)
        if description is not None:
            record["description"] = description.text
        out.decisions.append(record)
        if out.first_decision is None:
            out.first_decision = decision
        return decision, snap

    # ------------------------------------------------------------------------------------------------------
    def finish(self, sumo_collision: bool) -> None:
        """The step log, the metrics and the episode's row."""
        out, sc = self.out, self.sc
        out.steps, series = self._step_records()
        geometric_hit = bool(series is not None and series["contact"].any())
        collision = sumo_collision or geometric_hit
        cfg = self.runner.config
        # the rule-based baseline predicts from whether its rule fired after the trigger; others, first decision
        pred_intent = predicted_intent(self.controller, out.first_decision)
        pred_age = out.first_decision.age_group if out.first_decision else None
        m = compute_episode_metrics(out.steps, intent=sc.intent, pred_intent=pred_intent,
                                    nominal_speed=sc.ego_speed_mps, collision=collision, config=cfg.metrics)
        out.row.update({
            "triggered": int(m.triggered), "pred_intent": pred_intent or "", "pred_age": pred_age or "",
            "fallback": int(any(d.get("fallback") for d in out.decisions)),
            "min_ttc_s": "" if m.min_ttc_s is None else round(m.min_ttc_s, 4),
            "conflict": int(m.conflict), "collision": int(m.collision),
            "traversal_time_s": "" if m.traversal_time_s is None else round(m.traversal_time_s, 4),
            "braked": int(m.braked), "false_alarm": int(m.false_alarm),
            "speed_maintained": "" if m.speed_maintained is None else int(m.speed_maintained),
            "alpha": round(self.controller.alpha, 3), "error": "",
            "unnecessary_braking": int(m.unnecessary_braking), "n_triggers": m.n_triggers,
            "trigger_time_s": "" if m.trigger_time_s is None else round(m.trigger_time_s, 3),
            "min_distance_m": "" if m.min_distance_m is None else round(m.min_distance_m, 3),
            "max_decel_mps2": round(m.max_decel_mps2, 3), "stopped": int(m.stopped),
            "sumo_collision": int(sumo_collision), "intent_outcome": outcome_intent(out.steps),
            "sim_time_s": round(out.steps[-1].t, 2) if out.steps else 0.0,
            "reasoner": self.parts.spec.reasoner, "controller": self.parts.spec.controller,
            "preset": self.parts.spec.preset, "n_decisions": len(out.decisions),
            "aeb_activations": self.aeb.activations,
            "aeb_first_s": "" if self.aeb.first_t is None else round(self.aeb.first_t, 3),
            "track_start_s": "" if self.track_start_t is None else round(self.track_start_t, 3),
            **self._safety_measures(out.steps, series, float(cfg.metrics["conflict_ttc_s"])),
        })

    def _safety_measures(self, steps: list[StepRecord], series: dict[str, np.ndarray] | None,
                         threshold_s: float) -> dict[str, Any]:
        """Impact speed, speed reduction, PET, DRAC, TET and TIT (evaluation/safety_metrics.py) of the log."""
        if series is None:
            return {}
        g, sc, dt = self.world.geometry, self.sc, self.dt
        speeds = [s.ego_speed for s in steps]
        impact = sm.impact_speed_kmh(speeds, series["contact"].tolist())
        ttcs = [s.ttc for s in steps]
        front, ped_s = series["front_s"], series["ped_s"]
        half_w = self.runner.config.perception["corridor_half_width_m"]
        pet = None
        if sc.behaviour != "walk_in_lane":
            # the conflict zone: the ego's corridor across the pedestrian's path, a body wide along the ego's path
            lo, hi = g.conflict_s - PED_RADIUS_M, g.conflict_s + PED_RADIUS_M
            ego_in = (front >= lo) & (front - EGO_LENGTH_M <= hi)
            ped_in = series["offset"] <= half_w
            pet = sm.post_encroachment_time([s.t for s in steps], ego_in.tolist(), ped_in.tolist())
        drac = sm.max_drac(speeds, (ped_s - front - PED_RADIUS_M).tolist(), [s.ped_in_corridor for s in steps])
        return {"impact_speed_kmh": round(impact, 2),
                "speed_reduction_kmh": round(sm.speed_reduction_kmh(sc.ego_speed_kmh, impact), 2),
                "pet_s": "" if pet is None else round(pet, 3),
                "max_drac_mps2": "" if drac is None else (round(drac, 3) if math.isfinite(drac) else "inf"),
                "tet_s": round(sm.time_exposed_ttc(ttcs, dt, threshold_s), 3),
                "tit_s2": round(sm.time_integrated_ttc(ttcs, dt, threshold_s), 4)}

    def _step_records(self) -> tuple[list[StepRecord], dict[str, np.ndarray] | None]:
        """The 20 Hz log, with corridor membership, Eq. 11 TTC and the geometric collision check; and the
        per-step series the safety measures need (contact, the ego's front and the pedestrian along the ego's
        path, the pedestrian's distance from it)."""
        est, log, g = self.est, self.log, self.world.geometry
        half_w = self.runner.config.perception["corridor_half_width_m"]
        if not est.rows:
            return [], None
        rows = np.asarray(est.rows)
        ped_s, offsets = g.ego_path.project_many(rows[:, 5], rows[:, 6])
        odo = np.array([e[6] for e in log])
        in_corridor = (np.abs(offsets) <= half_w) & (ped_s > g.ego_start_s + odo)
        mask = None if self.runner.config.metrics["ttc_scope"] == "all" else in_corridor.tolist()
        ttcs = ttc_series(rows[:, 9].tolist(), est.dt, mask)
        heading = np.radians([e[8] for e in log])
        ux, uy = np.sin(heading), np.cos(heading)
        dx, dy = rows[:, 5] - rows[:, 1], rows[:, 6] - rows[:, 2]
        lon, lat = dx * ux + dy * uy, -dx * uy + dy * ux
        contact = ((lon >= -EGO_LENGTH_M - PED_RADIUS_M) & (lon <= PED_RADIUS_M)
                   & (np.abs(lat) <= EGO_WIDTH_M / 2 + PED_RADIUS_M))
        steps = [
            StepRecord(r[0], StateVector(*r), e[0], e[1], e[2], e[3], ttc, e[4], e[5], off, c, e[6], e[7])
            for r, e, ttc, off, c in zip(est.rows, log, ttcs, np.abs(offsets).tolist(), in_corridor.tolist(),
                                         strict=True)
        ]
        series = {"contact": contact, "front_s": g.ego_start_s + odo, "ped_s": ped_s, "offset": np.abs(offsets)}
        return steps, series


def outcome_intent(steps: list[StepRecord]) -> str:
    """What the pedestrian actually did: entered the corridor ahead of the ego at or after the trigger (or the
    zone entry when nothing triggered) -> non_yielding."""
    start = next((i for i, s in enumerate(steps) if s.triggered), None)
    if start is None:
        start = next((i for i, s in enumerate(steps) if s.zone_entry), 0)
    return "non_yielding" if any(s.ped_in_corridor for s in steps[start:]) else "yielding"
