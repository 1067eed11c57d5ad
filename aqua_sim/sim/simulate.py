"""The episode loop: a gesture flown by the attitude controller in simulated water.

Three clocks, each an integer multiple of the one below: the video frame period (1 / fps), the
control period (<= 20 ms, the real autopilot's 50 Hz) and the physics step (<= the MJCF
timestep). Hydrodynamic forces are recomputed before every physics step (dm_control's
``before_substep``); the controller and the allocator run once per control period.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from aqua_sim.config import check_fps
from aqua_sim.sim import gestures as gestures_mod
from aqua_sim.sim import hydro, robot, rotations
from aqua_sim.sim.autopilot import AUTOPILOT_YAML, SimConfig, load_sim_config
from aqua_sim.sim.control import AttitudeController, DepthController
from aqua_sim.sim.gestures import Gesture, Schedule, Variation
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


class AquaPhysics:
    """The robot model trimmed for one water, with buoyancy, drag and thrust applied by name."""

    def __init__(self, water: hydro.WaterParams, config: SimConfig, clocks: Clocks):
        self.water, self.config, self.clocks = water, config, clocks
        self.model = robot.load_model()
        self.trim = robot.trim_for(water, robot.dry_mass_kg(self.model), config.net_buoyancy_n)
        robot.apply_trim(self.model, self.trim)
        self.model.opt.timestep = clocks.physics_dt_s
        self.data = mujoco.MjData(self.model)
        mujoco.mj_setConst(self.model, self.data)
        self.state = robot.RobotState(self.model)
        self.drag = robot.hull_drag_params()
        self.hull_height_m = robot.hydrostatics().hull_height_m
        self.hull = self.state.hull_id
        self.com_body = self.state.com_body_m
        self.hips_rel_com = self.state.hip_pos_body_m - self.com_body
        self.cob_rel_com = self.trim.cob_body_m - self.com_body
        self.t_s = 0.0
        self.thrust_body = np.zeros((6, 2))

    def reset(self, pos_m, quat, lin_vel_body_m_s=(0, 0, 0), ang_vel_body_rad_s=(0, 0, 0)):
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        a, v = self.state.qpos_adr, self.state.qvel_adr
        quat = rotations.normalize(np.asarray(quat, float))
        self.data.qpos[a : a + 3] = pos_m
        self.data.qpos[a + 3 : a + 7] = quat
        self.data.qvel[v : v + 3] = rotations.to_matrix(quat) @ np.asarray(lin_vel_body_m_s)
        self.data.qvel[v + 3 : v + 6] = ang_vel_body_rad_s
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.t_s = 0.0

    def inertia_body(self) -> np.ndarray:
        """Hull inertia about its centre of mass (body frame), flippers lumped in."""
        i = self.model.body_inertia[self.hull] + np.zeros(3)
        for leg in robot.FLIPPER_BODIES:
            b = self.model.body(leg)
            r = b.pos + b.ipos - self.com_body
            i += b.mass[0] * (r @ r - r * r)
        return np.diag(i)

    def _apply_wrench(self) -> None:
        """Sets the hull's external force and torque for the coming physics step.

        Everything is summed in the body frame about the centre of mass, then rotated once.
        """
        d, s = self.data, self.state
        pos = d.qpos[s.qpos_adr : s.qpos_adr + 3]
        R = rotations.to_matrix(d.qpos[s.qpos_adr + 3 : s.qpos_adr + 7])
        vel = d.qvel[s.qvel_adr : s.qvel_adr + 3]
        w_body = d.qvel[s.qvel_adr + 3 : s.qvel_adr + 6]
        cob_z = pos[2] + R[2] @ self.trim.cob_body_m
        fraction = hydro.submerged_fraction(cob_z, self.hull_height_m)
        # Buoyancy acts along world +z, which is R's third row in body coordinates.
        f_buoy = hydro.buoyancy_force(self.trim.volume_m3, self.water, fraction)[2] * R[2]
        f_drag_w, t_drag_w = hydro.drag_wrench(
            R, vel, w_body, self.water.current_at(self.t_s), self.water, self.drag
        )
        f_drag, t_drag = R.T @ f_drag_w, R.T @ t_drag_w
        fx, fz = self.thrust_body[:, 0], self.thrust_body[:, 1]
        r = self.hips_rel_com
        force = f_buoy + f_drag
        force[0] += fx.sum()
        force[2] += fz.sum()
        torque = _cross(self.cob_rel_com, f_buoy) + t_drag + _cross(-self.com_body, f_drag)
        torque[0] += (r[:, 1] * fz).sum()
        torque[1] += (r[:, 2] * fx - r[:, 0] * fz).sum()
        torque[2] -= (r[:, 1] * fx).sum()
        d.xfrc_applied[self.hull, :3] = R @ force
        d.xfrc_applied[self.hull, 3:] = R @ torque

    def step(self) -> None:
        """One physics step with the hydrodynamic wrench of the current state."""
        self._apply_wrench()
        mujoco.mj_step(self.model, self.data)
        self.t_s += self.clocks.physics_dt_s


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross costs ten times more on tiny arrays)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _accumulate(acc: np.ndarray, R: np.ndarray, w_body: np.ndarray, dt: float) -> None:
    """Adds rotation about the roll (body x), pitch (body y) and yaw (world z) axes."""
    acc[0] += w_body[0] * dt
    acc[1] += w_body[1] * dt
    acc[2] += (R @ w_body)[2] * dt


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
    water = hydro.WaterParams() if water is None else water
    config = load_sim_config() if config is None else config
    if variation is None:
        if vary:
            if rng is None:
                raise ValueError("simulate_gesture(vary=True) needs an rng")
            variation = Variation.draw(rng)
        else:
            variation = Variation()
    physics_dt_max = config.physics_dt_max_s
    if physics_dt_max is None:
        physics_dt_max = float(robot.load_model().opt.timestep)
    clocks = Clocks.for_fps(fps, config.control_period_max_s, physics_dt_max)
    segments = gestures_mod.vary(gesture.segments(), variation)
    schedule = Schedule(segments, start_yaw_rad)

    sim = AquaPhysics(water, config, clocks)
    heading = rotations.from_euler(0.0, 0.0, start_yaw_rad)
    start_quat = rotations.mul(heading, rotations.from_euler(*variation.start_rpy_rad))
    sim.reset(start_pos_m, start_quat, variation.start_lin_vel_m_s, variation.start_ang_vel_rad_s)
    d, s = sim.data, sim.state
    attitude = AttitudeController(
        config.attitude,
        sim.inertia_body(),
        drag_torque=lambda w: hydro.angular_drag_torque_body(w, water, sim.drag),
    )
    depth = DepthController(config.depth)
    allocator = Allocator(s.hip_pos_body_m, config.flippers.max_thrust_n)
    flippers = FlipperBank(config.flippers)
    p = config.flippers

    n_frames = max(1, round(schedule.duration_s * fps))
    n_controls = max(
        n_frames * clocks.controls_per_frame, round(schedule.duration_s / clocks.control_dt_s)
    )
    seg_end_tick = {
        min(round(t / clocks.control_dt_s), n_controls): i for i, t in enumerate(schedule.t_end_s)
    }
    keys = ("t", "pos", "quat", "vel", "rate", "hips", "sp", "surge", "heave", "qpos")
    rec: dict[str, list] = {k: [] for k in keys}
    records: list[SegmentRecord] = []
    accumulated = np.zeros(3)
    depth_target = None

    for tick in range(n_controls + 1):
        t = tick * clocks.control_dt_s
        setpoint = schedule.at(t)
        if tick % clocks.controls_per_frame == 0 and len(rec["t"]) < n_frames:
            rec["t"].append(t)
            rec["pos"].append(s.pos(d).copy())
            rec["quat"].append(s.quat(d).copy())
            rec["vel"].append(s.lin_vel(d).copy())
            rec["rate"].append(s.ang_vel_body(d).copy())
            rec["hips"].append(s.hip_angles(d).copy())
            rec["sp"].append(setpoint.quat.copy())
            rec["surge"].append(setpoint.surge)
            rec["heave"].append(setpoint.heave)
            rec["qpos"].append(d.qpos.copy())
        if tick in seg_end_tick:
            i = seg_end_tick[tick]
            records.append(
                SegmentRecord(
                    index=i,
                    t_end_s=float(t),
                    target_quat=schedule.target_quat(i),
                    achieved_quat=s.quat(d).copy(),
                    commanded_rotation_rad=np.asarray(segments[i].rotation_rad),
                    accumulated_rotation_rad=accumulated.copy(),
                )
            )
            accumulated = np.zeros(3)
        if tick == n_controls:
            break

        quat = s.quat(d).copy()
        R = rotations.to_matrix(quat)
        preview = schedule.at(min(t + config.feedforward_preview_s, schedule.duration_s))
        torque = attitude.update(
            quat,
            s.ang_vel_body(d),
            setpoint.quat,
            setpoint.body_rate_rad_s,
            preview.body_acc_rad_s2,
            clocks.control_dt_s,
        )
        # Surge along the body x axis; heave along the world vertical, projected on the body's
        # x-z plane (the sway part cannot be produced).
        force_body = np.array([setpoint.surge * p.max_surge_n, 0.0, 0.0])
        force_body += R.T @ np.array([0.0, 0.0, setpoint.heave * p.max_heave_n])
        holding = gesture.depth_hold and setpoint.surge == 0.0 and setpoint.heave == 0.0
        if holding:
            z = float(s.pos(d)[2])
            if depth_target is None:
                depth_target = z
                depth.reset()
            fz_world = depth.update(z, depth_target, float(s.lin_vel(d)[2]), clocks.control_dt_s)
            force_body += R.T @ np.array([0.0, 0.0, fz_world])
        else:
            depth_target = None
        force_body[1] = 0.0
        sim.thrust_body = flippers.step(allocator.allocate(force_body, torque), clocks.control_dt_s)

        for _ in range(clocks.substeps_per_control):
            d.ctrl[s.hip_act_ids] = flippers.hinge_targets(sim.t_s)
            sim.step()
            _accumulate(
                accumulated, rotations.to_matrix(s.quat(d)), s.ang_vel_body(d), clocks.physics_dt_s
            )

    info = {
        "gesture": gesture.id,
        "label": gesture.label,
        "variation": variation.to_dict(),
        "water": dataclasses.asdict(water),
        "clocks": dataclasses.asdict(clocks),
        "trim": {"float_volume_m3": sim.trim.float_volume_m3, "ballast_kg": sim.trim.ballast_kg},
        "warnings": int(sum(w.number for w in d.warning)),
    }
    return Trajectory(
        fps=float(fps),
        t_s=np.asarray(rec["t"]),
        pos_m=np.asarray(rec["pos"]),
        quat=np.asarray(rec["quat"]),
        lin_vel_m_s=np.asarray(rec["vel"]),
        body_rate_rad_s=np.asarray(rec["rate"]),
        flipper_angle_rad=np.asarray(rec["hips"]),
        setpoint_quat=np.asarray(rec["sp"]),
        surge_cmd=np.asarray(rec["surge"]),
        heave_cmd=np.asarray(rec["heave"]),
        qpos=np.asarray(rec["qpos"]),
        segments=tuple(records),
        info=info,
    )
