"""The Aqua MJCF model: loading, name-based accessors, trim, and hydrostatic properties.

Everything that depends on the robot's geometry is read here from ``assets/aqua`` by name, so
the rest of the package never hard-codes an index.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from aqua_sim import ASSETS_DIR
from aqua_sim.sim.added_mass import AddedMass, ellipsoid_added_mass, equivalent_ellipsoid
from aqua_sim.sim.hydro import GRAVITY_M_S2, DragParams, WaterParams

AQUA_DIR = ASSETS_DIR / "aqua"
AQUA_XML = AQUA_DIR / "aqua.xml"
SCENE_XML = AQUA_DIR / "scene.xml"

#: Leg order of the Aqua software: front-left, mid-left, hind-left, front-right, ...
LEG_NAMES = ("front_left", "mid_left", "hind_left", "front_right", "mid_right", "hind_right")
HIP_JOINTS = tuple(f"hip_{leg}" for leg in LEG_NAMES)
FLIPPER_BODIES = tuple(f"flipper_{leg}" for leg in LEG_NAMES)
THRUST_SITES = tuple(f"thrust_{leg}" for leg in LEG_NAMES)
ROOT_JOINT = "root"
HULL_BODY = "hull"

# Drag coefficients on the hull faces (x: front, y: side, z: top), as in the public Aqua
# simulator; see assets/aqua/README.md.
HULL_CD = (0.9, 1.08, 1.28)
FLIPPER_PLATE_CD = 1.28
# Linear terms: same-scale stand-in values (BlueROV2, von Benzon et al. 2022), see
# assets/aqua/README.md.
HULL_LINEAR_DRAG_N_S_M = (4.03, 6.22, 5.18)
HULL_ANGULAR_LINEAR_DRAG_N_M_S = (0.07, 0.07, 0.07)
# Trim floats sit under the deck lid; their centroid height in the hull frame (m).
TRIM_FLOAT_Z_M = 0.04


@dataclasses.dataclass(frozen=True)
class Hydrostatics:
    """Displaced volume and centre of buoyancy of the robot, from its closed meshes."""

    volume_m3: float  # hull + dome + legs + flippers at the home pose
    centroid_body_m: np.ndarray  # (3,) volume centroid in the hull frame
    hull_height_m: float
    hull_extents_m: np.ndarray  # (3,) bounding box of the hull mesh
    hull_volume_m3: float  # the hull envelope alone (the body that carries added mass)


def _mesh_path(spec: mujoco.MjSpec, mesh_name: str) -> Path:
    return AQUA_DIR / spec.meshdir / spec.mesh(mesh_name).file


@functools.lru_cache(maxsize=1)
def hydrostatics() -> Hydrostatics:
    """Volume and centroid of the displaced water, computed with trimesh from the meshes."""
    spec = mujoco.MjSpec.from_file(str(AQUA_XML))
    volumes, centroids = [], []
    hull_mesh, hull_volume = None, 0.0
    for geom in spec.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = trimesh.load_mesh(_mesh_path(spec, geom.meshname))
            if geom.name == "hull_shell":
                hull_mesh, hull_volume = mesh, float(mesh.volume)
            offset = np.array(geom.pos, float)
            parent = geom.parent
            if parent.name != HULL_BODY:  # flippers: body offset from the hull, home pose
                offset = offset + np.array(parent.pos, float)
            volumes.append(mesh.volume)
            centroids.append(np.asarray(mesh.center_mass) + offset)
        elif geom.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
            radius, half_length = geom.size[0], geom.size[1]
            volumes.append(np.pi * radius**2 * 2.0 * half_length)
            centroids.append(np.array(geom.pos, float))
    if hull_mesh is None:
        raise RuntimeError(f"{AQUA_XML}: no geom named 'hull_shell'")
    volumes = np.asarray(volumes)
    centroid = (np.asarray(centroids) * volumes[:, None]).sum(0) / volumes.sum()
    return Hydrostatics(
        volume_m3=float(volumes.sum()),
        centroid_body_m=centroid,
        hull_height_m=float(hull_mesh.extents[2]),
        hull_extents_m=np.asarray(hull_mesh.extents, float),
        hull_volume_m3=hull_volume,
    )


@dataclasses.dataclass(frozen=True)
class Trim:
    """How the robot is trimmed for one water: floats (massless volume) or ballast (mass)."""

    float_volume_m3: float
    ballast_kg: float
    volume_m3: float  # total displaced volume including floats
    cob_body_m: np.ndarray  # centre of buoyancy, hull frame
    net_buoyancy_n: float  # buoyancy minus weight when fully submerged


def trim_for(water: WaterParams, dry_mass_kg: float, net_buoyancy_n: float) -> Trim:
    """Adds floats or ballast so that buoyancy minus weight equals ``net_buoyancy_n``.

    Divers trim an AUV for the water of the dive; the reference hull envelope alone displaces
    less than the robot's weight, so the Aqua carries trim floats under its deck lid.
    """
    hs = hydrostatics()
    rho = water.density_kg_m3
    needed_volume = (dry_mass_kg * GRAVITY_M_S2 + net_buoyancy_n) / (rho * GRAVITY_M_S2)
    float_volume = max(0.0, needed_volume - hs.volume_m3)
    ballast = max(0.0, rho * hs.volume_m3 - dry_mass_kg - net_buoyancy_n / GRAVITY_M_S2)
    volume = hs.volume_m3 + float_volume
    float_centroid = np.array([0.0, 0.0, TRIM_FLOAT_Z_M])
    cob = (hs.centroid_body_m * hs.volume_m3 + float_centroid * float_volume) / volume
    mass = dry_mass_kg + ballast
    net = rho * volume * GRAVITY_M_S2 - mass * GRAVITY_M_S2
    return Trim(float_volume, ballast, volume, cob, float(net))


@functools.lru_cache(maxsize=1)
def hull_drag_params() -> DragParams:
    """Per-axis drag of the hull and flipper plates, from the reference dimensions.

    Quadratic translational terms are 0.5 rho Cd A per face. Angular terms integrate the
    same face drag over the rotating hull (strip theory) and add the six flipper plates at
    their hip radius; see assets/aqua/README.md for the formulas.
    """
    hs = hydrostatics()
    length, width, height = hs.hull_extents_m
    rho = 1000.0
    cd_x, cd_y, cd_z = HULL_CD
    quad = (
        0.5 * rho * cd_x * width * height,
        0.5 * rho * cd_y * length * height,
        0.5 * rho * cd_z * length * width,
    )

    def face(cd, span, half_arm):
        # Two faces of one span, each sweeping out to +-half_arm: 2 * 2 * int 0.5 rho cd span r^3
        return 2.0 * rho * cd * span * half_arm**4 / 4.0

    model = load_model()
    plate_area = 0.16 * 0.05
    hips = np.array([model.body(b).pos for b in FLIPPER_BODIES])
    plates_roll = 0.5 * rho * FLIPPER_PLATE_CD * plate_area * np.sum(np.abs(hips[:, 1]) ** 3)
    plate_x = np.abs(hips[:, 0]) + 0.08  # plate centres sit 0.08 m aft of each hip
    plates_pitch = 0.5 * rho * FLIPPER_PLATE_CD * plate_area * np.sum(plate_x**3)
    ang_quad = (
        face(cd_z, length, width / 2) + face(cd_y, length, height / 2) + plates_roll,
        face(cd_z, width, length / 2) + face(cd_x, width, height / 2) + plates_pitch,
        face(cd_y, height, length / 2) + face(cd_x, height, width / 2),
    )
    return DragParams(
        quad_n_s2_m2=tuple(float(q) for q in quad),
        lin_n_s_m=HULL_LINEAR_DRAG_N_S_M,
        ang_quad_n_m_s2=tuple(float(q) for q in ang_quad),
        ang_lin_n_m_s=HULL_ANGULAR_LINEAR_DRAG_N_M_S,
    )


def hull_added_mass(density_kg_m3: float) -> AddedMass:
    """Added mass and inertia of the hull in water of this density: Lamb's ellipsoid with the
    hull envelope's proportions and volume (assets/aqua/README.md derives the numbers)."""
    hs = hydrostatics()
    axes = equivalent_ellipsoid(hs.hull_extents_m, hs.hull_volume_m3)
    return ellipsoid_added_mass(axes, density_kg_m3)


def load_model(xml_path: Path | str = AQUA_XML) -> mujoco.MjModel:
    """Compiles an MJCF file that contains the Aqua robot."""
    return mujoco.MjModel.from_xml_path(str(xml_path))


def dry_mass_kg(model: mujoco.MjModel) -> float:
    """Total mass of the robot's bodies (hull subtree)."""
    return float(model.body_subtreemass[model.body(HULL_BODY).id])


def apply_trim(model: mujoco.MjModel, trim: Trim) -> None:
    """Adds the trim ballast to the hull body in place (inertia scaled with the mass)."""
    if trim.ballast_kg <= 0.0:
        return
    hull = model.body(HULL_BODY).id
    scale = (model.body_mass[hull] + trim.ballast_kg) / model.body_mass[hull]
    model.body_mass[hull] *= scale
    model.body_inertia[hull] *= scale


class RobotState:
    """Name-based views into ``MjData`` for the hull and the six hips."""

    def __init__(self, model: mujoco.MjModel, prefix: str = ""):
        self.model = model
        self.hull_id = model.body(prefix + HULL_BODY).id
        root = model.joint(prefix + ROOT_JOINT)
        self.qpos_adr = int(root.qposadr[0])
        self.qvel_adr = int(root.dofadr[0])
        self.hip_qpos_adr = np.array([model.joint(prefix + j).qposadr[0] for j in HIP_JOINTS])
        self.hip_act_ids = np.array([model.actuator(prefix + j).id for j in HIP_JOINTS])
        self.hip_pos_body_m = np.array([model.body(prefix + b).pos for b in FLIPPER_BODIES])
        self.com_body_m = np.array(model.body_ipos[self.hull_id])

    def pos(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qpos_adr : self.qpos_adr + 3]

    def quat(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qpos_adr + 3 : self.qpos_adr + 7]

    def lin_vel(self, data: mujoco.MjData) -> np.ndarray:
        """World-frame velocity of the hull frame origin (free-joint convention)."""
        return data.qvel[self.qvel_adr : self.qvel_adr + 3]

    def ang_vel_body(self, data: mujoco.MjData) -> np.ndarray:
        return data.qvel[self.qvel_adr + 3 : self.qvel_adr + 6]

    def hip_angles(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.hip_qpos_adr]

    def rotation(self, data: mujoco.MjData) -> np.ndarray:
        return data.xmat[self.hull_id].reshape(3, 3)
