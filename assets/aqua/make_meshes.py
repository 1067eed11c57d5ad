"""Builds the Aqua hull, camera dome and flipper meshes with trimesh.

Run from anywhere: ``python assets/aqua/make_meshes.py``. The output in ``meshes/`` is committed;
rerunning the script reproduces it byte for byte (no randomness). Sizes are in metres and follow
README.md in this folder. Each mesh is closed (watertight) so that trimesh can compute its
volume and centroid for buoyancy.
"""

from pathlib import Path

import numpy as np
import trimesh

MESH_DIR = Path(__file__).resolve().parent / "meshes"

# Hull: rounded box 0.64 x 0.21 x 0.10 m plus a 0.02 m raised deck -> 0.64 x 0.21 x 0.12 m.
_HULL_HALF_EXTENTS_M = (0.32, 0.105, 0.05)
_HULL_DECK_HEIGHT_M = 0.02
_HULL_ROUNDNESS = 0.15  # superellipse exponent on the unit-sphere map; 1 = ellipsoid, 0 = box

# Camera dome: spherical cap on the front face (Aqua's forward camera window).
_DOME_RADIUS_M = 0.045
_DOME_HEIGHT_M = 0.03

# Flipper plate: 0.16 m chord x 0.05 m span x 0.003 m, hinge at the origin, pointing aft (-x).
_FLIPPER_SIZE_M = (0.16, 0.05, 0.003)


def _superellipsoid(half_extents, exponent, subdivisions=4):
    """Maps an icosphere onto a rounded box: watertight, smooth corners."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    n = sphere.vertices
    v = np.sign(n) * np.abs(n) ** exponent * np.asarray(half_extents)
    return trimesh.Trimesh(vertices=v, faces=sphere.faces, process=False)


def make_hull():
    """Rounded hull with a raised deck over the middle 80 % of its length."""
    a, b, c = _HULL_HALF_EXTENTS_M
    hull = _superellipsoid(_HULL_HALF_EXTENTS_M, _HULL_ROUNDNESS)
    v = hull.vertices.copy()
    x, y, z = v[:, 0] / a, v[:, 1] / b, v[:, 2] / c
    # Smooth plateau: 1 over the deck, falling to 0 at the hull's rounded rim.
    deck = np.clip(1.0 - np.abs(x / 0.8) ** 8, 0.0, 1.0) * np.clip(1.0 - np.abs(y / 0.8) ** 8, 0, 1)
    lift = np.clip(z, 0.0, 1.0) ** 2
    v[:, 2] += _HULL_DECK_HEIGHT_M * deck * lift
    # Put the origin at the middle of the overall 0.12 m height.
    v[:, 2] -= _HULL_DECK_HEIGHT_M / 2
    mesh = trimesh.Trimesh(vertices=v, faces=hull.faces, process=True)
    assert mesh.is_watertight, "hull mesh must be closed"
    return mesh


def make_dome():
    """Spherical cap, flat side at x = 0 and bulging towards +x, made by revolving its profile."""
    r, h = _DOME_RADIUS_M, _DOME_HEIGHT_M
    base_radius = np.sqrt(h * (2 * r - h))
    # Profile in (radial, axial): axis point on the flat face, rim, arc up to the apex on the axis.
    start = np.arcsin(base_radius / r)
    arc = np.linspace(start, 0.0, 12)
    profile = np.vstack([[0.0, 0.0], np.c_[r * np.sin(arc), r * np.cos(arc) - (r - h)]])
    mesh = trimesh.creation.revolve(profile, sections=32)  # axis = +z
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))  # z -> x
    assert mesh.is_watertight, "dome mesh must be closed"
    return mesh


def make_flipper():
    """Thin rounded plate with its hinge edge at the origin, extending aft along -x."""
    length, span, thickness = _FLIPPER_SIZE_M
    plate = _superellipsoid((length / 2, span / 2, thickness / 2), 0.2, subdivisions=2)
    plate.apply_translation((-length / 2, 0.0, 0.0))
    assert plate.is_watertight, "flipper mesh must be closed"
    return plate


def main(out_dir: Path = MESH_DIR):
    out_dir = Path(out_dir)
    out_dir.mkdir(exist_ok=True)
    for name, mesh in (("hull", make_hull()), ("dome", make_dome()), ("flipper", make_flipper())):
        path = out_dir / f"{name}.stl"
        mesh.export(path)
        print(
            f"{path.name}: {len(mesh.faces)} faces, volume {mesh.volume * 1e3:.3f} L, "
            f"extents {np.round(mesh.extents, 4).tolist()} m, "
            f"centroid {np.round(mesh.center_mass, 4).tolist()} m"
        )


if __name__ == "__main__":
    main()
