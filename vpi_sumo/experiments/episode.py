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

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vpi_sumo.control.base import ControlCommand, ControlInput, Controller
from vpi_sumo.control.controller import predicted_intent
from vpi_sumo.errors import ModelCallError
from vpi_sumo.evaluation.metrics import compute_episode_metrics
from vpi_sumo.evaluation.ttc import ttc_series
from vpi_sumo.experiments.config import ExperimentConfig, MethodSpec
from vpi_sumo.perception.state import StateEstimator, speed_toward
from vpi_sumo.perception.trigger import TriggerState
from vpi_sumo.reasoning.base import EpisodeContext, GroundTruth, Reasoner, ReasonerInput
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
from vpi_sumo.simulation.behaviours import EgoSeen, make_behaviour
from vpi_sumo.simulation.cues import CueModel, sample_profile
from vpi_sumo.simulation.network import TownLayout, load_layout
from vpi_sumo.simulation.scenario import Scenario
from vpi_sumo.simulation.world import PED_RADIUS_M, SHOULDER_RATIO, EpisodeWorld, SumoSession
from vpi_sumo.vision.base import VisionDescriber

STRIDE_M = 1.4  # one gait cycle (two steps) per 1.4 m walked: drives the renderer's limb swing
TRACK_S = 3.0  # seconds of pedestrian track drawn in the top-down view
END_MARGIN_M = 5.0  # run on this far past the traversal window before ending
EGO_LENGTH_M, EGO_WIDTH_M = 4.6, 1.9  # routes/ego.rou.xml vType "ego"
PROJECTION_WINDOW_M = 40.0
SLOWING_FRACTION = 0.7  # pedestrians see the ego as slowing for them below 70 % of its approach speed
REMOTE_SPOT = (-140.0, 8.5)  # west arm, north sidewalk, 140 m from the junction: the no-pedestrian baseline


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


def base_row(sc: Scenario, method: str) -> dict[str, Any]:
    return {
        "scenario_id": sc.id, "dataset": sc.dataset, "method": method, "seed": sc.seed, "age_group": sc.age_group,
        "intent": sc.intent, "ambiguity": sc.ambiguity, "behaviour": sc.behaviour,
        "ego_speed_kmh": sc.ego_speed_kmh, "ped_speed_mps": sc.ped_speed_mps, "ego_route": sc.ego_route,
        "occluder": int(sc.occluder),
    }


class EpisodeRunner:
    """Runs episodes in this process: one SUMO session, the network layout and the methods' parts, reused."""

    def __init__(self, config: ExperimentConfig, session: SumoSession | None = None) -> None:
        self.config = config
        self.session = session or SumoSession()
        self.layout: TownLayout = load_layout(config.network)
        self._parts: dict[str, MethodParts] = {}
        self._geometry = None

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
    def run(self, sc: Scenario, method: str | None, *, closed_loop: bool = True, render_every: int = 0,
            stop_at: float | None = None) -> EpisodeOutput:
        """One episode. ``render_every`` > 0 keeps every k-th front frame for an animation; ``stop_at`` ends
        the episode at that time and keeps a snapshot (used by ``vpi-sumo render``).

        The per-step work is what the closed loop needs now (s_t, the trigger, the controller); what only the
        logs need (TTC, corridor membership, the geometric collision check) is computed once, vectorised, when
        the episode ends.
        """
        cfg = self.config
        dt = cfg.step_length
        world = EpisodeWorld(
            self.session, self.layout, sc, net_file=cfg.network, step_length=dt, sumo_seed=sc.seed % 2**31,
            corridor_half_width=cfg.perception["corridor_half_width_m"],
            native_yielding=bool(cfg.simulation["native_yielding"]),
            extra_options={str(k): str(v) for k, v in cfg.simulation["sumo_options"].items()},
        )
        # the no-pedestrian baseline: the target stands far away on a side street and never interacts
        with_pedestrian = bool(cfg.simulation["pedestrian"])
        if not with_pedestrian:
            world.move_target(*REMOTE_SPOT)
        g = world.geometry
        behaviour = make_behaviour(sc.behaviour, g.marks, speed=sc.ped_speed_mps, age_group=sc.age_group,
                                   gap_s=sc.gap_s, params=sc.behaviour_params)
        cue_model = CueModel(sample_profile(sc.intent, sc.ambiguity, sc.age_group, sc.seed), sc.seed)
        parts = self.parts(method) if (closed_loop and method) else None
        out = EpisodeOutput(row=base_row(sc, method or "sumo_only"))
        est = StateEstimator(dt)
        trig = TriggerState(radius=cfg.perception["trigger_radius_m"], max_triggers=cfg.perception["max_triggers"])
        half_w = cfg.perception["corridor_half_width_m"]
        use_polygon = cfg.perception["is_junction"] == "polygon"
        radius = cfg.perception["trigger_radius_m"]
        toward_path = cfg.perception["rule_speed"] == "toward_path"
        traversal_m = float(cfg.metrics["traversal_distance_m"])
        cx, cy = g.ego_path.point_at(g.conflict_s)
        z0, z1 = g.safe_zones
        zone_sides = tuple(1.0 if g.ego_path.project(*z).offset >= 0 else -1.0 for z in g.safe_zones)
        radius2 = radius * radius
        max_t = cfg.max_duration_s
        conflict_s = g.conflict_s
        pass_s = conflict_s + half_w + EGO_LENGTH_M
        ego_start_s = g.ego_start_s
        slowing_speed = SLOWING_FRACTION * sc.ego_speed_mps
        # the pedestrian is always near its crosswalk: project onto the path's stretch around the conflict point
        project = g.ego_path.window(conflict_s - PROJECTION_WINDOW_M, conflict_s + PROJECTION_WINDOW_M).project
        point_at = g.walk_path.point_at
        est_update = est.update
        ego_read = world.ego_read
        target_xy = world.target_xy
        sim_step = world.step
        move_target = world.move_target
        behaviour_step = behaviour.step
        in_polygon = self.layout.in_junction
        controller = parts.controller if parts is not None else None
        if controller is not None:
            controller.reset()
        log: list[tuple[Any, ...]] = []  # per step: ego speed, mode, tier, decel, in junction, trig, odo, zone
        log_append = log.append
        traci_error = self.session.sim.TraCIException

        end_s: float | None = None  # ego arc length at which the episode may end
        zone_seen = False
        emergency = False
        last_cmd: float | None = None
        walked = prev_progress = 0.0
        last_xy: tuple[float, float] | None = None
        motion = behaviour_step(EgoSeen(0.0, dt, math.inf, False))
        t = round(world.time(), 6)
        while True:
            try:
                ex, ey, ev, eh, lane, odo = ego_read()
            except traci_error:
                break  # the ego has left the network
            ego_s = ego_start_s + odo
            px, py = target_xy()
            in_junction = in_polygon(ex, ey) if use_polygon else lane[0] == ":"
            near_zone = in_junction and (ex - cx) ** 2 + (ey - cy) ** 2 < radius2
            if controller is not None:
                row = est_update(t, ex, ey, ev, eh, px, py)
                d = row[9]
                triggered = trig.check(d, in_junction)
                zone_entry = near_zone and not zone_seen
                zone_seen = zone_seen or zone_entry
                decision = None
                if triggered:
                    decision = self._decide(world, sc, parts, est, t, out, cue_model, motion, walked)
                if (triggered or zone_entry) and end_s is None:
                    end_s = ego_s + traversal_m + END_MARGIN_M
                has_triggered = trig.has_triggered
                offset = away_speed = toward = 0.0
                if has_triggered or emergency or decision is not None:
                    # path relations: only read by the controllers after a trigger or in EMERGENCY
                    pp = project(px, py)
                    offset = pp.offset
                    nlx, nly = pp.normal_left
                    v_normal = row[7] * nlx + row[8] * nly
                    # n_away (Eq. 9): inside the corridor, the path normal toward the nearer safe zone (curb);
                    # outside it, away from the path on the pedestrian's own side, so that walking on toward
                    # the far curb only counts once the pedestrian has cleared the corridor
                    if -half_w <= offset <= half_w:
                        nearer0 = (px - z0[0]) ** 2 + (py - z0[1]) ** 2 <= (px - z1[0]) ** 2 + (py - z1[1]) ** 2
                        away_sign = zone_sides[0] if nearer0 else zone_sides[1]
                    else:
                        away_sign = 1.0 if offset > 0 else -1.0
                    away_speed = away_sign * v_normal
                    # the rule-based baseline's "speed toward": toward the path (default) or the bumper
                    if toward_path:
                        toward = -v_normal if offset >= 0 else v_normal
                    else:
                        toward = speed_toward(row)
                cmd: ControlCommand = controller.step(ControlInput(
                    t, dt, ev, d, abs(offset), away_speed, toward, decision, has_triggered))
                if cmd.resumed:
                    trig.reset()
                emergency = cmd.mode == "EMERGENCY"
                speed_cmd = cmd.speed_command
                if speed_cmd is not None or last_cmd is not None:
                    world.command_ego(speed_cmd)
                last_cmd = speed_cmd
                log_append((ev, cmd.mode, cmd.tier, cmd.decel, in_junction, triggered, odo, zone_entry, eh))
                if render_every and out.n_steps % render_every == 0:
                    snap = self._snapshot(world, sc, est, t, cue_model, motion, walked, parts)
                    out.animation.append(_render_front(self.config, snap))
            elif near_zone and end_s is None:
                end_s = ego_s + traversal_m + END_MARGIN_M
            if not with_pedestrian:
                sim_step()
                out.n_steps += 1
                t = round(t + dt, 6)
                if (end_s is not None and ego_s > end_s) or t >= max_t:
                    break
                continue
            # the pedestrian's script sees the ego (it is part of the simulated world, not of perception)
            to_conflict = conflict_s - ego_s
            motion = behaviour_step(EgoSeen(t, dt, to_conflict / ev if to_conflict >= 0 and ev >= 0.05
                                            else math.inf, ego_s > pass_s, ev < slowing_speed))
            progress = motion.progress
            walked += abs(progress - prev_progress)
            prev_progress = progress
            nx, ny = point_at(progress)
            if (nx, ny) != last_xy:  # a standing pedestrian needs no new puppet command
                move_target(nx, ny)
                last_xy = (nx, ny)
            if stop_at is not None and t >= stop_at - 1e-9:
                out.row["snapshot"] = self._snapshot(world, sc, est, t, cue_model, motion, walked, parts)
                break
            sim_step()
            out.n_steps += 1
            t = round(t + dt, 6)
            if (end_s is not None and ego_s > end_s) or t >= max_t:
                break
        if controller is not None:
            out.steps, geometric_hit = self._step_records(est, log, g, half_w)
            self._finish_row(out, sc, parts, world.sumo_collision or geometric_hit, world.sumo_collision)
        return out

    def _step_records(self, est: StateEstimator, log: list[tuple[Any, ...]], g: Any,
                      half_w: float) -> tuple[list[StepRecord], bool]:
        """The 20 Hz log, with corridor membership, Eq. 11 TTC and the geometric collision check."""
        if not est.rows:
            return [], False
        rows = np.asarray(est.rows)
        ped_s, offsets = g.ego_path.project_many(rows[:, 5], rows[:, 6])
        odo = np.array([e[6] for e in log])
        in_corridor = (np.abs(offsets) <= half_w) & (ped_s > g.ego_start_s + odo)
        mask = None if self.config.metrics["ttc_scope"] == "all" else in_corridor.tolist()
        ttcs = ttc_series(rows[:, 9].tolist(), est.dt, mask)
        heading = np.radians([e[8] for e in log])
        ux, uy = np.sin(heading), np.cos(heading)
        dx, dy = rows[:, 5] - rows[:, 1], rows[:, 6] - rows[:, 2]
        lon, lat = dx * ux + dy * uy, -dx * uy + dy * ux
        hit = bool(np.any((lon >= -EGO_LENGTH_M - PED_RADIUS_M) & (lon <= PED_RADIUS_M)
                          & (np.abs(lat) <= EGO_WIDTH_M / 2 + PED_RADIUS_M)))
        steps = [
            StepRecord(r[0], StateVector(*r), e[0], e[1], e[2], e[3], ttc, e[4], e[5], off, c, e[6], e[7])
            for r, e, ttc, off, c in zip(est.rows, log, ttcs, np.abs(offsets).tolist(), in_corridor.tolist(),
                                         strict=True)
        ]
        return steps, hit

    # ------------------------------------------------------------------------------------------------------
    def _decide(self, world: EpisodeWorld, sc: Scenario, parts: MethodParts, est: StateEstimator, t: float,
                out: EpisodeOutput, cue_model: CueModel, motion: Any, walked: float) -> Decision:
        """The trigger: capture the frame(s), describe, export the buffer, reason once."""
        buffer = est.buffer()
        if out.buffer is None:
            out.buffer = buffer
        reasoner = parts.reasoner
        want_frame = parts.describer is not None or reasoner.needs_frame or self.config.output["frames"]
        frame = None
        if want_frame:
            snap = self._snapshot(world, sc, est, t, cue_model, motion, walked, parts)
            frame = _render_front(self.config, snap)
            if self.config.output["frames"]:
                stem = f"{sc.id}__{parts.spec.name}__trigger{len(out.decisions) + 1}"
                out.frames[f"{stem}_front.png"] = frame
        description: Description | None = None
        vision_error = None
        if parts.describer is not None and frame is not None:
            try:
                description = parts.describer.describe(frame)
            except ModelCallError as exc:
                vision_error = f"vision {exc.kind}: {exc}"
        context = EpisodeContext(sc.id, parts.spec.name, sc.seed, t)
        truth = GroundTruth(sc.intent, sc.age_group) if reasoner.reads_ground_truth else None  # type: ignore[arg-type]
        inp = ReasonerInput(trajectory=buffer, context=context, frame=frame if reasoner.needs_frame else None,
                            description=description, ground_truth=truth, **_vision_error_kw(vision_error))
        start = time.perf_counter()
        try:
            decision = reasoner.decide(inp)
        except ModelCallError as exc:
            decision = Decision.conservative(f"model call failed: {exc.kind}: {exc}")
        if not decision.latency_s:
            decision.latency_s = time.perf_counter() - start
        if frame is not None and self.config.output["frames"]:
            # the top-down view shows the tier rings of the alpha the decision sets
            alpha_for = getattr(parts.controller, "alpha_for", None)
            alpha = alpha_for(decision) if alpha_for and decision.intent == "non_yielding" else snap.alpha
            top = _render_topdown(self.config, dataclasses.replace(snap, alpha=alpha))
            out.frames[f"{stem}_topdown.png"] = top
        out.decisions.append(_decision_record(decision, context, parts.spec, description))
        if out.first_decision is None:
            out.first_decision = decision
        return decision

    def _snapshot(self, world: EpisodeWorld, sc: Scenario, est: StateEstimator, t: float, cue_model: CueModel,
                  motion: Any, walked: float, parts: MethodParts | None) -> SceneSnapshot:
        g = world.geometry
        ego, vehicles = world.vehicles_view()
        px, py = world.target_xy()
        ex, ey = ego.x, ego.y
        moving = abs(motion.speed) > 0.2
        heading = g.walk_path.heading_at(motion.progress)
        if not motion.facing_forward:
            heading = (heading + 180.0) % 360.0
        cues = cue_model.cues_at(t, self.config.step_length, moving=moving, motion_heading=heading,
                                 road_heading=g.road_heading, along_heading=g.along_heading, ped_xy=(px, py),
                                 ego_xy=(ex, ey), phase=motion.phase)
        h = sc.resolved_height()
        target = PedestrianView("ped_target", px, py, h, h * SHOULDER_RATIO, sc.age_group, cues,  # type: ignore[arg-type]
                                walk_phase=2 * math.pi * walked / STRIDE_M, stooped=sc.stooped, cane=sc.cane)
        peds = (target, *world.bystander_views(t))
        n_track = int(TRACK_S / self.config.step_length)
        track = tuple((r[5], r[6]) for r in est.rows[-n_track:])
        alpha = parts.controller.alpha if parts is not None else 1.0
        return SceneSnapshot(t=t, ego=ego, vehicles=vehicles, pedestrians=peds, tracks={"ped_target": track},
                             ego_path=g.ego_path.as_tuples(), path_half_width=self.config.perception[
                                 "corridor_half_width_m"], alpha=alpha,
                             trigger_radius=self.config.perception["trigger_radius_m"])

    def _finish_row(self, out: EpisodeOutput, sc: Scenario, parts: MethodParts, collision: bool,
                    sumo_collision: bool) -> None:
        decisions = out.decisions
        # the rule-based baseline predicts from whether its rule fired after the trigger; others, first decision
        pred_intent = predicted_intent(parts.controller, out.first_decision)
        pred_age = out.first_decision.age_group if out.first_decision else None
        m = compute_episode_metrics(out.steps, intent=sc.intent, pred_intent=pred_intent,
                                    nominal_speed=sc.ego_speed_mps, collision=collision,
                                    config=self.config.metrics)
        alpha = parts.controller.alpha
        outcome = _outcome_intent(out.steps)
        out.row.update({
            "triggered": int(m.triggered), "pred_intent": pred_intent or "", "pred_age": pred_age or "",
            "fallback": int(any(d.get("fallback") for d in decisions)),
            "min_ttc_s": "" if m.min_ttc_s is None else round(m.min_ttc_s, 4),
            "conflict": int(m.conflict), "collision": int(m.collision),
            "traversal_time_s": "" if m.traversal_time_s is None else round(m.traversal_time_s, 4),
            "braked": int(m.braked), "false_alarm": int(m.false_alarm),
            "speed_maintained": "" if m.speed_maintained is None else int(m.speed_maintained),
            "alpha": round(alpha, 3), "error": "",
            "unnecessary_braking": int(m.unnecessary_braking), "n_triggers": m.n_triggers,
            "trigger_time_s": "" if m.trigger_time_s is None else round(m.trigger_time_s, 3),
            "min_distance_m": "" if m.min_distance_m is None else round(m.min_distance_m, 3),
            "max_decel_mps2": round(m.max_decel_mps2, 3), "stopped": int(m.stopped),
            "sumo_collision": int(sumo_collision), "intent_outcome": outcome,
            "sim_time_s": round(out.steps[-1].t, 2) if out.steps else 0.0,
        })


def _vision_error_kw(vision_error: str | None) -> dict[str, Any]:
    fields = getattr(ReasonerInput, "__dataclass_fields__", {})
    return {"vision_error": vision_error} if "vision_error" in fields else {}


def _outcome_intent(steps: list[StepRecord]) -> str:
    """What the pedestrian actually did: entered the corridor ahead of the ego at or after the trigger (or the
    zone entry when nothing triggered) -> non_yielding."""
    start = next((i for i, s in enumerate(steps) if s.triggered), None)
    if start is None:
        start = next((i for i, s in enumerate(steps) if s.zone_entry), 0)
    return "non_yielding" if any(s.ped_in_corridor for s in steps[start:]) else "yielding"


def _decision_record(decision: Decision, context: EpisodeContext, spec: MethodSpec,
                     description: Description | None) -> dict[str, Any]:
    try:
        from vpi_sumo.reasoning.log import decision_record  # noqa: PLC0415

        rec = decision_record(decision, context, method=spec.name, backend=spec.backend)
    except ImportError:  # pragma: no cover - the reasoning log module ships with the package
        rec = {"scenario_id": context.scenario_id, "method": spec.name}
    rec.setdefault("intent", decision.intent)
    rec.setdefault("age_group", decision.age_group)
    rec.setdefault("fallback", decision.fallback)
    rec.setdefault("latency_s", decision.latency_s)
    rec["t"] = round(context.t, 3)
    if description is not None:
        rec["description"] = description.text
    return rec


def _render_front(config: ExperimentConfig, snap: SceneSnapshot) -> np.ndarray:
    from vpi_sumo.render import front, geometry  # noqa: PLC0415

    return front.render_front(geometry.load_geometry(config.network), snap)


def _render_topdown(config: ExperimentConfig, snap: SceneSnapshot) -> np.ndarray:
    from vpi_sumo.render import geometry, topdown  # noqa: PLC0415

    return topdown.render_topdown(geometry.load_geometry(config.network), snap)
