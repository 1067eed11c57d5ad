"""The robot folder keeps MuJoCo Menagerie's shape, and every element is named."""

import filecmp

import mujoco
import pytest
import trimesh

from aqua_sim.sim import robot

AQUA = robot.AQUA_DIR


def test_folder_has_the_menagerie_contract():
    for name in (
        "aqua.xml",
        "scene.xml",
        "README.md",
        "LICENSE",
        "CHANGELOG.md",
        "make_meshes.py",
        "make_thumbnail.py",
        "aqua.png",
        "meshes/hull.stl",
        "meshes/dome.stl",
        "meshes/flipper.stl",
    ):
        assert (AQUA / name).is_file(), name


def test_thumbnail_is_a_picture_of_the_robot():
    import cv2

    image = cv2.imread(str(AQUA / "aqua.png"))
    assert image is not None and image.shape == (512, 640, 3)
    b, g, r = (image[..., i].astype(int) for i in range(3))
    yellow = (r > 180) & (g > 140) & (b < 80)  # the shell material of aqua.xml
    assert yellow.mean() > 0.05


def test_mesh_script_reproduces_the_committed_meshes(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_meshes", AQUA / "make_meshes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(tmp_path)
    for name in ("hull.stl", "dome.stl", "flipper.stl"):
        assert filecmp.cmp(tmp_path / name, AQUA / "meshes" / name, shallow=False), name
        assert trimesh.load_mesh(tmp_path / name).is_watertight


@pytest.mark.parametrize("xml", [robot.AQUA_XML, robot.SCENE_XML], ids=lambda p: p.name)
def test_every_element_is_named(xml):
    model = mujoco.MjModel.from_xml_path(str(xml))
    kinds = {
        "body": (model.nbody, mujoco.mjtObj.mjOBJ_BODY),
        "joint": (model.njnt, mujoco.mjtObj.mjOBJ_JOINT),
        "geom": (model.ngeom, mujoco.mjtObj.mjOBJ_GEOM),
        "site": (model.nsite, mujoco.mjtObj.mjOBJ_SITE),
        "actuator": (model.nu, mujoco.mjtObj.mjOBJ_ACTUATOR),
        "camera": (model.ncam, mujoco.mjtObj.mjOBJ_CAMERA),
    }
    for kind, (count, obj) in kinds.items():
        start = 1 if kind == "body" else 0  # body 0 is the world
        for i in range(start, count):
            assert mujoco.mj_id2name(model, obj, i), f"unnamed {kind} {i} in {xml.name}"


def test_model_matches_the_reference_figures():
    model = robot.load_model()
    assert robot.dry_mass_kg(model) == pytest.approx(16.41, abs=0.01)
    assert 16.4 <= robot.dry_mass_kg(model) <= 17.0
    assert model.key("home") is not None
    assert {model.camera(i).name for i in range(model.ncam)} >= {"front", "track"}
    assert model.site("front_camera") is not None
    hips = [model.body(b).pos for b in robot.FLIPPER_BODIES]
    assert [h[0] for h in hips] == pytest.approx([0.254, 0.0, -0.254] * 2)
    assert [abs(h[1]) for h in hips] == pytest.approx([0.15] * 6)
    extents = robot.hydrostatics().hull_extents_m
    assert extents == pytest.approx([0.64, 0.21, 0.12], abs=1e-3)
    for leg in robot.FLIPPER_BODIES:
        assert model.body(leg).mass[0] == pytest.approx(0.065)
