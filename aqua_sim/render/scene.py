"""One condition's MuJoCo scene: the Aqua robot attached into an arena built for the condition.

The arena is a floor (and, for pools, walls) with procedural textures made here with numpy and
OpenCV, a water surface seen from below, objects (rocks, pipes, plants, kelp, coral, debris,
pool lane lines and ropes) as trimesh meshes, a sun light, and the listener's camera.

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

import cv2
import mujoco
import numpy as np
import trimesh

from aqua_sim.conditions import (
    CLEAR_RADIUS_M,
    FLOOR_OBJECT_MAX_HEIGHT_M,
    TEXTURES,
    Condition,
    ObjectSpec,
)
from aqua_sim.sim.robot import AQUA_XML, HULL_BODY

ROBOT_PREFIX = "speaker/"
CAMERA_NAME = "listener"
ROBOT_GEOM_GROUP = 2  # aqua.xml puts every robot geom in group 2
ARENA_GEOM_GROUP = 0
TEXTURE_PX = 256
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


# ------------------------------------------------------------------ procedural textures


def _noise(rng: np.random.Generator, n: int, slope: float) -> np.ndarray:
    """Tileable fractal noise in [0, 1] with a 1/f^slope amplitude spectrum (FFT synthesis)."""
    f = np.fft.fftfreq(n)
    radius = np.hypot(*np.meshgrid(f, f))
    radius[0, 0] = 1.0
    spectrum = np.fft.fft2(rng.standard_normal((n, n))) / radius**slope
    spectrum[0, 0] = 0.0
    x = np.real(np.fft.ifft2(spectrum))
    return (x - x.min()) / (np.ptp(x) + 1e-12)


def _mix(a: np.ndarray, b, t: np.ndarray) -> np.ndarray:
    return a * (1 - t[..., None]) + np.asarray(b) * t[..., None]


def _copies(n: int, x: float, y: float):
    """A shape's position and its copies one texture over, so drawn shapes tile."""
    return [(x + dx, y + dy) for dx in (-n, 0, n) for dy in (-n, 0, n)]


def _stones(rng, img, count, size_px, colour_lo, colour_hi, shade=0.25):
    n = img.shape[0]
    for _ in range(count):
        x, y = rng.uniform(0, n, 2)
        a, b = rng.uniform(0.5, 1.0, 2) * size_px
        angle = float(rng.uniform(0, 180))
        colour = rng.uniform(colour_lo, colour_hi)
        for k, scale in ((0, 1.0), (1, 0.6)):  # body, then a lit top for a rounded look
            c = tuple(float(v) for v in np.clip(colour * (1 + shade * k), 0, 1))
            axes = (max(1, int(a * scale)), max(1, int(b * scale)))
            for px, py in _copies(n, x - k * 0.15 * a, y - k * 0.15 * b):
                cv2.ellipse(img, (int(px), int(py)), axes, angle, 0, 360, c, -1, cv2.LINE_AA)


def _strokes(rng, img, count, length_px, width_px, colour_lo, colour_hi):
    n = img.shape[0]
    for _ in range(count):
        x, y = rng.uniform(0, n, 2)
        angle = rng.uniform(0, 2 * np.pi)
        length = rng.uniform(0.5, 1.0) * length_px
        colour = tuple(float(v) for v in rng.uniform(colour_lo, colour_hi))
        dx, dy = length * np.cos(angle), length * np.sin(angle)
        for px, py in _copies(n, x, y):
            p0, p1 = (int(px), int(py)), (int(px + dx), int(py + dy))
            cv2.line(img, p0, p1, colour, int(width_px), cv2.LINE_AA)


def _tiles(rng, n, per_side, base, spread, grout):
    img = np.empty((n, n, 3))
    step = n // per_side
    for i in range(per_side):
        for j in range(per_side):
            img[i * step : (i + 1) * step, j * step : (j + 1) * step] = base + rng.uniform(
                -spread, spread, 3
            )
    line = max(1, step // 12)
    for k in range(per_side):
        img[k * step : k * step + line, :] = grout
        img[:, k * step : k * step + line] = grout
    return img * (0.95 + 0.1 * _noise(rng, n, 1.2)[..., None])


def make_texture(name: str, rng: np.random.Generator, n: int = TEXTURE_PX) -> np.ndarray:
    """(n, n, 3) uint8 tileable texture of one ``conditions.TEXTURES`` kind, before tinting."""
    fine, coarse = _noise(rng, n, 1.0), _noise(rng, n, 1.8)
    if name == "pool_tiles":
        img = _tiles(rng, n, 8, np.array([0.86, 0.92, 0.95]), 0.02, (0.55, 0.6, 0.62))
    elif name == "mosaic_tiles":
        img = _tiles(rng, n, 32, np.array([0.35, 0.6, 0.8]), 0.12, (0.8, 0.85, 0.85))
    elif name == "concrete":
        img = _mix(np.array([0.52, 0.52, 0.5]), [0.68, 0.67, 0.64], 0.6 * coarse + 0.4 * fine)
        img *= 1 - 0.25 * (rng.random((n, n)) < 0.01)[..., None]
    elif name == "sand":
        img = _mix(np.array([0.66, 0.6, 0.46]), [0.86, 0.8, 0.64], 0.5 * fine + 0.5 * coarse)
    elif name == "sand_ripples":
        x = np.arange(n) * 2 * np.pi * 6 / n
        warp = 4.0 * (coarse - 0.5)
        ripple = 0.5 + 0.5 * np.sin(x[None, :] + warp + 2 * np.pi * _noise(rng, n, 2.5))
        img = _mix(np.array([0.62, 0.57, 0.44]), [0.86, 0.8, 0.64], 0.6 * ripple + 0.4 * fine)
    elif name == "gravel":
        img = _mix(np.array([0.35, 0.33, 0.3]), [0.5, 0.48, 0.44], fine)
        _stones(rng, img, 900, n / 40, (0.3, 0.28, 0.25), (0.75, 0.72, 0.68))
    elif name == "pebbles":
        img = _mix(np.array([0.6, 0.56, 0.45]), [0.75, 0.7, 0.58], fine)
        _stones(rng, img, 160, n / 14, (0.35, 0.33, 0.3), (0.8, 0.78, 0.72))
    elif name == "mud":
        img = _mix(np.array([0.22, 0.2, 0.15]), [0.42, 0.37, 0.28], 0.8 * coarse + 0.2 * fine)
    elif name in ("rock", "algae_rock"):
        ridged = 1 - np.abs(2 * _noise(rng, n, 1.4) - 1)
        img = _mix(np.array([0.3, 0.29, 0.27]), [0.62, 0.6, 0.56], 0.7 * ridged + 0.3 * fine)
        if name == "algae_rock":
            patch = np.clip((_noise(rng, n, 2.0) - 0.45) * 5, 0, 1)
            img = _mix(img, [0.22, 0.42, 0.12], 0.8 * patch)
    elif name == "seagrass":
        img = _mix(np.array([0.6, 0.56, 0.42]), [0.78, 0.73, 0.58], fine)
        _strokes(rng, img, 700, n / 10, 2, (0.1, 0.3, 0.05), (0.3, 0.55, 0.2))
    elif name == "coral_rubble":
        img = _mix(np.array([0.7, 0.66, 0.55]), [0.88, 0.84, 0.74], fine)
        _strokes(rng, img, 500, n / 16, 3, (0.7, 0.55, 0.5), (0.98, 0.92, 0.88))
        _stones(rng, img, 120, n / 24, (0.5, 0.45, 0.4), (0.9, 0.85, 0.8))
    else:
        raise ValueError(f"unknown texture {name!r}; valid: {', '.join(TEXTURES)}")
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)


# ------------------------------------------------------------------ object meshes


def _bumpy(rng, mesh: trimesh.Trimesh, amplitude: float, lobes: int) -> trimesh.Trimesh:
    """Displaces a unit sphere radially by a smooth random field (sum of random lobes)."""
    v = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    dirs = rng.normal(size=(lobes, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    field = (np.maximum(v @ dirs.T, 0) ** 3 * rng.uniform(-1, 1, lobes)).sum(1)
    return trimesh.Trimesh(v * (1 + amplitude * field)[:, None], mesh.faces, process=False)


def _blade(base, direction, length, width, bend, segments=3) -> trimesh.Trimesh:
    """A tapered strip (plant blade, kelp frond), both faces, from ``base`` along ``direction``."""
    side = np.cross(direction, [0, 0, 1.0])
    side = (
        side / (np.linalg.norm(side) + 1e-9) if np.linalg.norm(side) > 1e-6 else np.array([1, 0, 0])
    )
    verts = []
    for k in range(segments + 1):
        s = k / segments
        centre = base + direction * length * s + bend * s * s
        half = 0.5 * width * (1 - 0.8 * s)
        verts += [centre - side * half, centre + side * half]
    faces = []
    for k in range(segments):
        a, b, c, d = 2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3
        faces += [(a, b, d), (a, d, c), (a, d, b), (a, c, d)]  # both windings: two-sided
    return trimesh.Trimesh(np.array(verts), np.array(faces), process=False)


def object_mesh(kind: str, size_m: float, rng: np.random.Generator) -> trimesh.Trimesh:
    """A mesh for one object, in its own frame with the floor contact at z = 0."""
    if kind == "rock":
        m = _bumpy(rng, trimesh.creation.icosphere(2), 0.35, 6)
        m.apply_scale(0.5 * size_m * np.array([1.0, rng.uniform(0.6, 1.0), rng.uniform(0.35, 0.7)]))
        m.apply_translation([0, 0, -0.25 * m.bounds[0][2]])  # partly buried
    elif kind == "coral":
        if rng.random() < 0.5:  # brain / boulder coral
            m = _bumpy(rng, trimesh.creation.icosphere(2), 0.15, 12)
            m.apply_scale(0.5 * size_m * np.array([1.0, 1.0, 0.6]))
            m.apply_translation([0, 0, 0.2 * size_m])
        else:  # branching coral: cones from a common base
            parts = []
            for _ in range(int(rng.integers(4, 9))):
                tilt = rng.uniform(0, 0.7)
                az = rng.uniform(0, 2 * np.pi)
                axis = np.array(
                    [np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)]
                )
                cone = trimesh.creation.cone(
                    0.06 * size_m, size_m * rng.uniform(0.5, 1.0), sections=8
                )
                cone.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], axis))
                parts.append(cone)
            m = trimesh.util.concatenate(parts)
    elif kind == "pipe":
        length = size_m * rng.uniform(6, 15)
        m = trimesh.creation.cylinder(0.5 * size_m, length, sections=18)
        m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        m.apply_translation([0, 0, 0.4 * size_m])
    elif kind in ("plant", "kelp"):
        blades = []
        stems = int(rng.integers(4, 10)) if kind == "plant" else int(rng.integers(1, 3))
        for _ in range(stems):
            base = np.array([*rng.normal(0, 0.05 * size_m, 2), 0.0])
            lean = np.array([*rng.normal(0, 0.25, 2), 1.0])
            lean /= np.linalg.norm(lean)
            bend = np.array([*rng.normal(0, 0.15 * size_m, 2), 0.0])
            width = (0.05 if kind == "plant" else 0.3) * rng.uniform(0.6, 1.4)
            height = size_m * rng.uniform(0.6, 1.0)
            blades.append(
                _blade(base, lean, height, width, bend, segments=3 if kind == "plant" else 8)
            )
            if kind == "kelp":  # fronds along the stipe
                for s in np.linspace(0.2, 0.95, 6):
                    p = base + lean * height * s + bend * s * s
                    d = np.array([*rng.normal(0, 1, 2), 0.3])
                    blades.append(_blade(p, d / np.linalg.norm(d), 1.0, 0.3, np.zeros(3), 2))
        m = trimesh.util.concatenate(blades)
    elif kind == "debris":
        shape = rng.integers(4)
        if shape == 0:  # tyre
            m = trimesh.creation.torus(
                0.4 * size_m, 0.12 * size_m, major_sections=20, minor_sections=8
            )
            m.apply_translation([0, 0, 0.12 * size_m])
        elif shape == 1:  # can / barrel on its side
            m = trimesh.creation.cylinder(0.25 * size_m, size_m, sections=14)
            m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
            m.apply_translation([0, 0, 0.25 * size_m])
        else:  # crate or plank
            extents = size_m * (
                np.array([1.0, 0.8, 0.6]) if shape == 2 else np.array([2.0, 0.2, 0.05])
            )
            m = trimesh.creation.box(extents)
            m.apply_translation([0, 0, 0.5 * extents[2]])
    else:
        raise ValueError(f"object kind {kind!r} has no mesh (lane lines and ropes are boxes)")
    return m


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
) -> ArenaScene:
    """Builds and compiles the scene of one condition; ``rng`` draws textures and objects.

    The elements are added in a fixed order (floor, walls, surface, objects), each drawing from
    ``rng`` in turn, so a condition and a seed always give the same scene.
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
