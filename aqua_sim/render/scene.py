"""One condition's MuJoCo scene: the Aqua robot attached into an arena built for the condition.

The arena is a floor (and, for pools, walls) with procedural textures, a water surface seen from
below, objects (rocks, pipes, plants, kelp, coral, debris from :mod:`aqua_sim.render.props`;
pool lane lines and ropes made here), a sun light, and the listener's camera.

The scene is composed with MuJoCo's ``MjSpec`` rather than dm_control's ``mjcf``: MjSpec is
native to mujoco >= 3.5 (no extra dependency), takes textures and meshes straight from numpy
buffers (no files written), attaches the robot's own MJCF with a name prefix in one call, and
compiles in milliseconds; ``mjcf`` would add dm_control and its asset-file round trip for no
feature we need.

Every object is visual only (no collisions) and stays out of the swimming volume: objects that
rise more than ``FLOOR_OBJECT_MAX_HEIGHT_M`` above the floor are placed outside
``CLEAR_RADIUS_M`` of the start position, so neither the speaker nor the hovering listener
camera can meet one. Counts and placements come from the generator passed in.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import trimesh

from aqua_sim.conditions import (
    CLEAR_RADIUS_M,
    FLOOR_OBJECT_MAX_HEIGHT_M,
    Condition,
    ObjectSpec,
)
from aqua_sim.render.props import make_texture, object_mesh
from aqua_sim.sim.robot import AQUA_XML, HULL_BODY

ROBOT_PREFIX = "speaker/"
CAMERA_NAME = "listener"
ROBOT_GEOM_GROUP = 2  # aqua.xml puts every robot geom in group 2
ARENA_GEOM_GROUP = 0
#: The camera stays this far under the surface and above the floor (m).
SURFACE_MARGIN_M = 0.5
FLOOR_MARGIN_M = FLOOR_OBJECT_MAX_HEIGHT_M + 0.4
WALL_MARGIN_M = 0.6
#: Depth-buffer range as multiples of the model extent (MuJoCo's convention).
_EXTENT_M = 10.0
_ZNEAR_M, _ZFAR_M = 0.05, 250.0
#: Farthest object placement (m from the start position); beyond it even type I water hides
#: everything at the dataset's camera heights.
_MAX_OBJECT_RADIUS_M = 35.0
#: A plane's third size is its rendering grid; a fine grid costs llvmpipe dearly.
_PLANE_GRID_M = 5.0
# Open meshes (blades) have no volume; shell inertia keeps the compiler from refusing them.
_SHELL_INERTIA = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL


# ------------------------------------------------------------------ the robot, for rendering


def robot_spec() -> mujoco.MjSpec:
    """The robot from aqua.xml, ready to attach into an arena."""
    return mujoco.MjSpec.from_file(str(AQUA_XML))


# ------------------------------------------------------------------ composition


@dataclasses.dataclass(frozen=True)
class Placement:
    kind: str
    pos_m: tuple[float, float, float]
    yaw_rad: float
    size_m: float
    height_m: float


@dataclasses.dataclass
class ArenaScene:
    """A compiled scene and what the renderer needs to know about it."""

    model: mujoco.MjModel
    spec: mujoco.MjSpec
    condition: Condition
    floor_z_m: float
    camera_z_limits_m: tuple[float, float]  # (lowest, highest) the listener may hover
    camera_xy_limits_m: tuple[float, float]  # and its |x|, |y| limits (inside pool walls)
    placements: tuple[Placement, ...]
    robot_prefix: str = ROBOT_PREFIX
    camera_name: str = CAMERA_NAME

    def robot_geom_ids(self) -> np.ndarray:
        hull = self.model.body(self.robot_prefix + HULL_BODY).id
        root = self.model.body_rootid
        return np.flatnonzero(root[self.model.geom_bodyid] == root[hull])


def set_robot_colour(model: mujoco.MjModel, rgb, prefix: str = ROBOT_PREFIX) -> None:
    """Recolours the robot's shell in place (no recompile); ``rgb`` display values 0-1."""
    model.mat_rgba[model.material(prefix + "shell").id, :3] = rgb


def _tinted(rgb: np.ndarray, tint) -> np.ndarray:
    return np.clip(rgb * np.asarray(tint) + 0.5, 0, 255).astype(np.uint8)


def _add_textured_material(spec, name, rgb: np.ndarray, size_m: float, **kwargs):
    tex = spec.add_texture(
        name=name,
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        width=rgb.shape[1],
        height=rgb.shape[0],
        nchannel=3,
    )
    tex.data = np.ascontiguousarray(rgb).tobytes()
    mat = spec.add_material(
        name=name, texuniform=True, texrepeat=[1 / size_m, 1 / size_m], **kwargs
    )
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
    return mat


#: Height and footprint radius of each object kind per unit of its drawn size (see object_mesh).
_HEIGHT_PER_SIZE = {
    "rock": 0.6,
    "coral": 0.8,
    "pipe": 0.9,
    "plant": 1.0,
    "kelp": 1.0,
    "debris": 0.8,
}
_FOOTPRINT_PER_SIZE = {
    "rock": 0.5,
    "coral": 0.6,
    "pipe": 8.0,
    "plant": 0.4,
    "kelp": 0.15,
    "debris": 1.0,
}


def _place(rng, obj: ObjectSpec, arena_half: np.ndarray, floor_z: float):
    """Count and positions of one object kind, kept out of the swimming volume."""
    out = []
    count = int(rng.integers(obj.count[0], obj.count[1] + 1))
    r_max = min(_MAX_OBJECT_RADIUS_M, float(arena_half.min()) - 0.5)
    for _ in range(count):
        size = float(rng.uniform(*obj.size_m))
        height, footprint = size * _HEIGHT_PER_SIZE[obj.kind], size * _FOOTPRINT_PER_SIZE[obj.kind]
        if obj.kind == "kelp":
            height = min(height, -floor_z - SURFACE_MARGIN_M)
        tall = height > FLOOR_OBJECT_MAX_HEIGHT_M
        r_min = CLEAR_RADIUS_M + footprint if tall else 0.0
        if r_min >= r_max:
            continue
        r = rng.uniform(r_min, r_max)  # uniform in radius: denser near the swimming volume
        az = rng.uniform(-np.pi, np.pi)
        out.append(
            Placement(
                obj.kind,
                (r * math.cos(az), r * math.sin(az), floor_z),
                float(rng.uniform(-np.pi, np.pi)),
                size,
                height,
            )
        )
    return out


def compose_scene(
    condition: Condition,
    rng: np.random.Generator,
    width: int,
    height: int,
    *,
    extra_robots: tuple[str, ...] = (),
) -> ArenaScene:
    """Builds and compiles the scene of one condition; ``rng`` draws textures and objects.

    The elements are added in a fixed order (floor, walls, surface, objects), each drawing from
    ``rng`` in turn, so a condition and a seed always give the same scene. ``extra_robots``
    are name prefixes of more Aqua robots to attach (a conversation's listener, "listener/"),
    drawn like the speaker but left out of its box and mask.
    """
    c = condition
    half = np.asarray(c.arena.half_size_m, float)
    robot = robot_spec()
    spec = _empty_spec(c, robot, width, height)
    _add_floor(spec, c, rng, half)
    if c.arena.walls:
        _add_walls(spec, c, rng, half)
    _add_surface(spec, rng, half)
    placements = _add_objects(spec, c, rng, half)
    _add_sun(spec, c)
    spec.worldbody.add_camera(
        name=CAMERA_NAME, pos=[3.0, 0.0, -c.start_depth_m], fovy=c.camera.fovy_deg
    )
    spec.worldbody.add_frame().attach_body(robot.body(HULL_BODY), ROBOT_PREFIX, "")
    for prefix in extra_robots:
        spec.worldbody.add_frame().attach_body(robot_spec().body(HULL_BODY), prefix, "")
    model = spec.compile()
    set_robot_colour(model, c.robot.rgb)
    return ArenaScene(
        model=model,
        spec=spec,
        condition=c,
        floor_z_m=c.floor_z_m,
        camera_z_limits_m=(c.floor_z_m + FLOOR_MARGIN_M, -SURFACE_MARGIN_M),
        camera_xy_limits_m=(float(half[0]) - WALL_MARGIN_M, float(half[1]) - WALL_MARGIN_M),
        placements=tuple(placements),
    )


def _empty_spec(c: Condition, robot: mujoco.MjSpec, width: int, height: int) -> mujoco.MjSpec:
    """The arena's spec before any geometry: the robot's physics options, the view's clip planes,
    shadow and anti-aliasing quality, off-screen size, field of view and the listener's lamp."""
    spec = mujoco.MjSpec()
    spec.modelname = f"aqua_{c.id}"
    spec.option.timestep = robot.option.timestep
    spec.option.integrator = robot.option.integrator
    spec.stat.extent = _EXTENT_M
    spec.stat.center = [0.0, 0.0, -c.start_depth_m]
    vis = spec.visual
    vis.map.znear, vis.map.zfar = _ZNEAR_M / _EXTENT_M, _ZFAR_M / _EXTENT_M
    vis.quality.shadowsize = c.quality.shadow_size_px
    vis.quality.offsamples = c.quality.msaa_samples
    vis.global_.offwidth, vis.global_.offheight = width, height
    vis.global_.fovy = c.camera.fovy_deg
    vis.headlight.ambient = [c.light.ambient] * 3
    vis.headlight.diffuse = [0.12] * 3  # the listener's own lamp, a weak fill light
    vis.headlight.specular = [0.0] * 3
    return spec


def _add_floor(spec: mujoco.MjSpec, c: Condition, rng, half: np.ndarray) -> None:
    arena = c.arena
    floor_rgb = _tinted(make_texture(arena.floor_texture, rng), arena.floor_tint)
    _add_textured_material(spec, "floor", floor_rgb, arena.floor_texture_size_m, specular=0.1)
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[half[0], half[1], _PLANE_GRID_M],
        pos=[0, 0, c.floor_z_m], material="floor", group=ARENA_GEOM_GROUP, contype=0,
        conaffinity=0,
    )  # fmt: skip


def _add_walls(spec: mujoco.MjSpec, c: Condition, rng, half: np.ndarray) -> None:
    """Four planes facing into the pool (boxes would smear the texture along their height)."""
    arena, floor_z = c.arena, c.floor_z_m
    wall_rgb = _tinted(make_texture(arena.wall_texture, rng), arena.wall_tint)
    _add_textured_material(spec, "wall", wall_rgb, arena.wall_texture_size_m, specular=0.1)
    h, r = -floor_z / 2, math.sqrt(0.5)
    for name, pos, quat, size in (
        ("wall_north", [half[0], 0, floor_z + h], [r, 0, -r, 0], [h, half[1], _PLANE_GRID_M]),
        ("wall_south", [-half[0], 0, floor_z + h], [r, 0, r, 0], [h, half[1], _PLANE_GRID_M]),
        ("wall_west", [0, half[1], floor_z + h], [r, r, 0, 0], [half[0], h, _PLANE_GRID_M]),
        ("wall_east", [0, -half[1], floor_z + h], [r, -r, 0, 0], [half[0], h, _PLANE_GRID_M]),
    ):
        spec.worldbody.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, pos=pos, quat=quat, size=size,
            material="wall", group=ARENA_GEOM_GROUP, contype=0, conaffinity=0,
        )  # fmt: skip


def _add_surface(spec: mujoco.MjSpec, rng, half: np.ndarray) -> None:
    """The surface seen from below: bright where the sky shows through."""
    surface_rgb = _tinted(make_texture("sand", rng), (0.75, 0.95, 1.1))
    _add_textured_material(spec, "surface", surface_rgb, 3.0, emission=0.6, specular=0.0)
    spec.worldbody.add_geom(
        name="surface", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[half[0], half[1], _PLANE_GRID_M],
        pos=[0, 0, 0], quat=[0, 1, 0, 0], material="surface", group=ARENA_GEOM_GROUP,
        contype=0, conaffinity=0,
    )  # fmt: skip


def _add_objects(spec: mujoco.MjSpec, c: Condition, rng, half: np.ndarray) -> list[Placement]:
    """Every object kind of the condition, in its order: lane lines and ropes as their own
    shapes, the rest as random meshes placed on the floor outside the swimming volume."""
    placements: list[Placement] = []
    for i, obj in enumerate(c.objects):
        if obj.kind == "lane_line":
            placements += _lane_lines(spec, rng, obj, i, half, c.floor_z_m)
            continue
        if obj.kind == "lane_rope":
            placements += _lane_ropes(spec, rng, obj, i, half)
            continue
        for k, p in enumerate(_place(rng, obj, half, c.floor_z_m)):
            name = f"{obj.kind}_{i}_{k}"
            mesh = object_mesh(obj.kind, p.size_m, rng)
            spec.add_mesh(
                name=name, uservert=mesh.vertices.ravel().tolist(),
                userface=mesh.faces.ravel().tolist(), inertia=_SHELL_INERTIA,
            )  # fmt: skip
            colour = np.clip(
                np.asarray(obj.colour) * (1 + obj.colour_jitter * rng.uniform(-1, 1, 3)), 0, 1
            )
            spec.worldbody.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=list(p.pos_m),
                euler=[0, 0, p.yaw_rad], rgba=[*colour, 1.0], group=ARENA_GEOM_GROUP,
                contype=0, conaffinity=0,
            )  # fmt: skip
            placements.append(p)
    return placements


def _add_sun(spec: mujoco.MjSpec, c: Condition) -> None:
    """A directional light from the sun's azimuth and elevation (degrees in the condition)."""
    light = c.light
    az, el = math.radians(light.sun_azimuth_deg), math.radians(light.sun_elevation_deg)
    towards_sun = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    spec.worldbody.add_light(
        name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, pos=list(20 * towards_sun),
        dir=list(-towards_sun), diffuse=[light.intensity] * 3, ambient=[0, 0, 0],
        specular=[0.15] * 3, castshadow=c.quality.shadow_size_px > 0,
    )  # fmt: skip


def _lane_lines(spec, rng, obj, index, half, floor_z):
    """Dark stripes on a pool floor, running along x, evenly spaced across y."""
    count = int(rng.integers(obj.count[0], obj.count[1] + 1))
    width = float(rng.uniform(*obj.size_m))
    out = []
    for k in range(count):
        y = (k + 0.5) / count * 2 * half[1] - half[1]
        name = f"lane_line_{index}_{k}"
        spec.worldbody.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, y, floor_z + 0.004],
            size=[half[0] - 2.0, width / 2, 0.004], rgba=[*obj.colour, 1], group=ARENA_GEOM_GROUP,
            contype=0, conaffinity=0,
        )  # fmt: skip
        out.append(Placement("lane_line", (0.0, y, floor_z), 0.0, width, 0.008))
    return out


def _lane_ropes(spec, rng, obj, index, half):
    """Float ropes at the surface along x; each rope one mesh of beads."""
    count = int(rng.integers(obj.count[0], obj.count[1] + 1))
    out = []
    for k in range(count):
        radius = 0.5 * float(rng.uniform(*obj.size_m))
        y = (k + 1) / (count + 1) * 2 * half[1] - half[1]
        beads = []
        for x in np.arange(-half[0] + 0.5, half[0] - 0.5, 3.5 * radius):
            bead = trimesh.creation.icosahedron()  # 20 faces: ropes are long, keep them cheap
            bead.apply_scale([1.6 * radius, radius, radius])
            bead.apply_translation([x, 0, 0])
            beads.append(bead)
        mesh = trimesh.util.concatenate(beads)
        name = f"lane_rope_{index}_{k}"
        spec.add_mesh(
            name=name, uservert=mesh.vertices.ravel().tolist(), userface=mesh.faces.ravel().tolist()
        )
        spec.worldbody.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=[0, y, -radius],
            rgba=[*obj.colour, 1], group=ARENA_GEOM_GROUP, contype=0, conaffinity=0,
        )  # fmt: skip
        out.append(Placement("lane_rope", (0.0, y, -radius), 0.0, 2 * radius, 2 * radius))
    return out
