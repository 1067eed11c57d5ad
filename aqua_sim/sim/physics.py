"""The robot model in one water: trim, and the hydrostatic and hydrodynamic wrench applied by
name before every physics step (dm_control's ``before_substep``).

Added mass (``sim/added_mass.py``) enters in two ways, each exact at the simulation's step:
the added *inertia* is diagonal in the hull frame, as MuJoCo's body inertia is, so it is added
to the hull body's inertia and MuJoCo integrates it (gyroscopic term included); the added
*mass* differs between surge, sway and heave, which a body's single scalar mass cannot hold,
so it is applied as a force solved together with the step's other forces
(``added_mass.force_body``), plus the Munk moment. docs/simulation.md says why.
"""

from __future__ import annotations

import mujoco
import numpy as np

from aqua_sim.sim import added_mass, hydro, robot, rotations
from aqua_sim.sim.autopilot import SimConfig
from aqua_sim.sim.hydro import GRAVITY_M_S2


class AquaPhysics:
    """The robot model trimmed for one water, with buoyancy, drag, thrust and added mass."""

    def __init__(self, water: hydro.WaterParams, config: SimConfig, clocks):
        self.water, self.config, self.clocks = water, config, clocks
        self.model = robot.load_model()
        self.trim = robot.trim_for(water, robot.dry_mass_kg(self.model), config.net_buoyancy_n)
        robot.apply_trim(self.model, self.trim)
        self.state = robot.RobotState(self.model)
        self.hull = self.state.hull_id
        self.added = robot.hull_added_mass(water.density_kg_m3).scaled(config.added_mass_scale)
        self._added_mass = np.asarray(self.added.mass_kg)
        self.model.body_inertia[self.hull] += self.added.inertia_kg_m2
        self.model.opt.timestep = clocks.physics_dt_s
        self.data = mujoco.MjData(self.model)
        mujoco.mj_setConst(self.model, self.data)
        self.mass_kg = float(self.model.body_subtreemass[self.hull])  # ballast included
        self.drag = robot.hull_drag_params()
        self.hull_height_m = robot.hydrostatics().hull_height_m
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
        """Hull inertia about its centre of mass (body frame), flippers lumped in, added
        inertia included: what the autopilot's torque feedforward has to accelerate."""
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
        current = self.water.current_at(self.t_s)
        f_drag_w, t_drag_w = hydro.drag_wrench(R, vel, w_body, current, self.water, self.drag)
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
        if self.config.added_mass_scale:
            v_body = R.T @ vel
            v_rel = R.T @ (vel - current)
            weight = -self.mass_kg * GRAVITY_M_S2 * R[2]
            force += added_mass.force_body(
                self._added_mass, self.mass_kg, force + weight, v_body, v_rel, w_body
            )
            torque += added_mass.munk_torque_body(self._added_mass, v_rel)
        d.xfrc_applied[self.hull, :3] = R @ force
        d.xfrc_applied[self.hull, 3:] = R @ torque

    def step(self) -> None:
        """One physics step with the hydrodynamic wrench of the current state."""
        self._apply_wrench()
        mujoco.mj_step(self.model, self.data)
        self.t_s += self.clocks.physics_dt_s


_cross = added_mass._cross
