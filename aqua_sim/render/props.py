"""Procedural props of the arena: floor and wall textures (numpy and OpenCV) and object meshes
(trimesh) for rocks, pipes, plants, kelp, coral and debris. Every draw comes from the generator
passed in, so a seed always gives the same textures and shapes. Sizes in metres, textures in
pixels.
"""

from __future__ import annotations

import cv2
import numpy as np
import trimesh

from aqua_sim.conditions import TEXTURES

TEXTURE_PX = 256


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
