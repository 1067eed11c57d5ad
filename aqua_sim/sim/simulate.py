"""The episode loop: a gesture flown by the attitude controller in simulated water.

Three clocks, each an integer multiple of the one below: the video frame period (1 / fps), the
control period (<= 20 ms, the real autopilot's 50 Hz) and the physics step (<= the MJCF
timestep). Hydrodynamic forces are recomputed before every physics step (dm_control's
``before_substep``); the controller and the allocator run once per control period.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from aqua_sim.config import check_fps
from aqua_sim.sim import gestures as gestures_mod
from aqua_sim.sim import hydro, robot, rotations
from aqua_sim.sim.autopilot import AUTOPILOT_YAML, SimConfig, load_sim_config
from aqua_sim.sim.control import AttitudeController, DepthController
from aqua_sim.sim.gestures import Gesture, Schedule, Variation
from aqua_sim.sim.physics import AquaPhysics
from aqua_sim.sim.thrust import Allocator, FlipperBank
from aqua_sim.sim.trajectory import SegmentRecord, Trajectory

__all__ = [
    "AUTOPILOT_YAML",
    "AquaPhysics",
    "Clocks",
    "SimConfig",
    "load_sim_config",
    "simulate_gesture",
]


@dataclasses.dataclass(frozen=True)
class Clocks:
    """Frame, control and physics periods (s), nested by integer ratios."""

    frame_dt_s: float
    control_dt_s: float
    physics_dt_s: float
    controls_per_frame: int
    substeps_per_control: int

    @staticmethod
    def for_fps(fps: float, control_period_max_s: float, physics_dt_max_s: float) -> Clocks:
        frame_dt = 1.0 / check_fps(fps)
        controls = max(1, math.ceil(frame_dt / control_period_max_s - 1e-9))
        control_dt = frame_dt / controls
        substeps = max(1, math.ceil(control_dt / physics_dt_max_s - 1e-9))
        clocks = Clocks(frame_dt, control_dt, control_dt / substeps, controls, substeps)
        assert abs(clocks.controls_per_frame * clocks.control_dt_s - frame_dt) < 1e-12
        assert abs(clocks.substeps_per_control * clocks.physics_dt_s - control_dt) < 1e-12
        assert control_dt <= control_period_max_s + 1e-12
        return clocks


class Autopilot:
    """The attitude and depth loops, the thrust allocator and the flippers, run once per
    control period: setpoint in, flipper thrust out."""

    def __init__(self, sim: AquaPhysics, config: SimConfig, water: hydro.WaterParams, depth_hold):
        self.sim, self.config, self.depth_hold = sim, config, depth_hold
        self.attitude = AttitudeController(
            config.attitude,
            sim.inertia_body(),
            drag_torque=lambda w: hydro.angular_drag_torque_body(w, water, sim.drag),
        )
        self.depth = DepthController(config.depth)
        self.allocator = Allocator(sim.state.hip_pos_body_m, config.flippers.max_thrust_n)
        self.flippers = FlipperBank(config.flippers)
        self.depth_target: float | None = None

    def command(self, setpoint, preview, dt_s: float) -> np.ndarray:
        """Flipper thrust (6, 2) for the coming control period."""
        d, s, p = self.sim.data, self.sim.state, self.config.flippers
        quat = s.quat(d).copy()
        R = rotations.to_matrix(quat)
        torque = self.attitude.update(
            quat, s.ang_vel_body(d), setpoint.quat, setpoint.body_rate_rad_s,
            preview.body_acc_rad_s2, dt_s,
        )  # fmt: skip
        # Surge along the body x axis; heave along the world vertical, projected on the body's
        # x-z plane (the sway part cannot be produced).
        force_body = np.array([setpoint.surge * p.max_surge_n, 0.0, 0.0])
        force_body += R.T @ np.array([0.0, 0.0, setpoint.heave * p.max_heave_n])
        if self.depth_hold and setpoint.surge == 0.0 and setpoint.heave == 0.0:
            z = float(s.pos(d)[2])
            if self.depth_target is None:
                self.depth_target = z
                self.depth.reset()
            fz_world = self.depth.update(z, self.depth_target, float(s.lin_vel(d)[2]), dt_s)
            force_body += R.T @ np.array([0.0, 0.0, fz_world])
        else:
            self.depth_target = None
        force_body[1] = 0.0
        return self.flippers.step(self.allocator.allocate(force_body, torque), dt_s)


class _Recorder:
    """Samples the state at every frame and the attitude at every segment end."""

    _KEYS = ("t", "pos", "quat", "vel", "rate", "hips", "sp", "surge", "heave", "qpos")

    def __init__(self, schedule: Schedule, clocks: Clocks, fps: float):
        self.schedule, self.clocks = schedule, clocks
        self.n_frames = max(1, round(schedule.duration_s * fps))
        self.n_controls = max(
            self.n_frames * clocks.controls_per_frame,
            round(schedule.duration_s / clocks.control_dt_s),
        )
        self.segment_end = {
            min(round(t / clocks.control_dt_s), self.n_controls): i
            for i, t in enumerate(schedule.t_end_s)
        }
        self.rows: dict[str, list] = {k: [] for k in self._KEYS}
        self.segments: list[SegmentRecord] = []
        self.turned = np.zeros(3)  # rotation about roll, pitch, yaw since the segment began

    def sample(self, tick: int, t: float, sim: AquaPhysics, setpoint) -> None:
        d, s = sim.data, sim.state
        if tick % self.clocks.controls_per_frame == 0 and len(self.rows["t"]) < self.n_frames:
            values = (
                t, s.pos(d), s.quat(d), s.lin_vel(d), s.ang_vel_body(d), s.hip_angles(d),
                setpoint.quat, setpoint.surge, setpoint.heave, d.qpos,
            )  # fmt: skip
            for key, value in zip(self._KEYS, values, strict=True):
                self.rows[key].append(np.copy(value) if isinstance(value, np.ndarray) else value)
        if tick in self.segment_end:
            i = self.segment_end[tick]
            self.segments.append(
                SegmentRecord(
                    index=i,
                    t_end_s=float(t),
                    target_quat=self.schedule.target_quat(i),
                    achieved_quat=s.quat(d).copy(),
                    commanded_rotation_rad=np.asarray(self.schedule.segments[i].rotation_rad),
                    accumulated_rotation_rad=self.turned.copy(),
                )
            )
            self.turned = np.zeros(3)

    def accumulate(self, sim: AquaPhysics, dt_s: float) -> None:
        """Adds the step's rotation about the roll (body x), pitch (body y) and yaw (world z)."""
        q, w = sim.state.quat(sim.data), sim.state.ang_vel_body(sim.data)
        self.turned[0] += w[0] * dt_s
        self.turned[1] += w[1] * dt_s
        self.turned[2] += (rotations.to_matrix(q) @ w)[2] * dt_s

    def trajectory(self, fps: float, info: dict) -> Trajectory:
        r = {k: np.asarray(v) for k, v in self.rows.items()}
        return Trajectory(
            fps=float(fps), t_s=r["t"], pos_m=r["pos"], quat=r["quat"], lin_vel_m_s=r["vel"],
            body_rate_rad_s=r["rate"], flipper_angle_rad=r["hips"], setpoint_quat=r["sp"],
            surge_cmd=r["surge"], heave_cmd=r["heave"], qpos=r["qpos"],
            segments=tuple(self.segments), info=info,
        )  # fmt: skip


def _variation(vary: bool, rng, variation: Variation | None) -> Variation:
    if variation is not None:
        return variation
    if not vary:
        return Variation()
    if rng is None:
        raise ValueError("simulate_gesture(vary=True) needs an rng")
    return Variation.draw(rng)


def _clocks(config: SimConfig, fps: float) -> Clocks:
    physics_dt_max = config.physics_dt_max_s
    if physics_dt_max is None:
        physics_dt_max = float(robot.load_model().opt.timestep)
    return Clocks.for_fps(fps, config.control_period_max_s, physics_dt_max)


def simulate_gesture(
    gesture: Gesture,
    *,
    rng: np.random.Generator | None = None,
    water: hydro.WaterParams | None = None,
    fps: float = 30.0,
    vary: bool = True,
    start_pos_m=(0.0, 0.0, -2.0),
    start_yaw_rad: float = 0.0,
    config: SimConfig | None = None,
    variation: Variation | None = None,
) -> Trajectory:
    """Flies one instance of ``gesture`` and samples it at ``fps``.

    With ``vary`` the instance's tempo, amplitude and start noise are drawn from ``rng``
    (required then); pass ``variation`` to fix them instead. The same inputs always give a
    bit-identical trajectory. ``water`` defaults to still fresh water at 1000 kg/m^3.
    """
    # 1. The instance: water, autopilot settings, variation, clocks and setpoint schedule.
    water = hydro.WaterParams() if water is None else water
    config = load_sim_config() if config is None else config
    variation = _variation(vary, rng, variation)
    clocks = _clocks(config, fps)
    schedule = Schedule(gestures_mod.vary(gesture.segments(), variation), start_yaw_rad)

    # 2. The robot at its start pose, with the start noise of this instance.
    sim = AquaPhysics(water, config, clocks)
    heading = rotations.from_euler(0.0, 0.0, start_yaw_rad)
    start_quat = rotations.mul(heading, rotations.from_euler(*variation.start_rpy_rad))
    sim.reset(start_pos_m, start_quat, variation.start_lin_vel_m_s, variation.start_ang_vel_rad_s)
    pilot = Autopilot(sim, config, water, gesture.depth_hold)
    recorder = _Recorder(schedule, clocks, fps)

    # 3. Fly: the autopilot once per control period, physics (and flapping) at every step.
    for tick in range(recorder.n_controls + 1):
        t = tick * clocks.control_dt_s
        setpoint = schedule.at(t)
        recorder.sample(tick, t, sim, setpoint)
        if tick == recorder.n_controls:
            break
        preview = schedule.at(min(t + config.feedforward_preview_s, schedule.duration_s))
        sim.thrust_body = pilot.command(setpoint, preview, clocks.control_dt_s)
        for _ in range(clocks.substeps_per_control):
            sim.data.ctrl[sim.state.hip_act_ids] = pilot.flippers.hinge_targets(sim.t_s)
            sim.step()
            recorder.accumulate(sim, clocks.physics_dt_s)

    # 4. The trajectory, with what was drawn and what the physics said.
    info = {
        "gesture": gesture.id,
        "label": gesture.label,
        "variation": variation.to_dict(),
        "water": dataclasses.asdict(water),
        "clocks": dataclasses.asdict(clocks),
        "trim": {"float_volume_m3": sim.trim.float_volume_m3, "ballast_kg": sim.trim.ballast_kg},
        "added_mass": dataclasses.asdict(sim.added),
        "warnings": int(sum(w.number for w in sim.data.warning)),
    }
    return recorder.trajectory(fps, info)
