"""Renders ``aqua.png``, the model's thumbnail (as MuJoCo Menagerie's model folders have one).

Run from anywhere: ``python assets/aqua/make_thumbnail.py``. The picture is the robot in
scene.xml's tank, home pose, seen from a free camera 1.1 m away, front-left and a little above,
640 x 512; it is committed and only
needs remaking when the model's look changes (GL drivers differ in the last bits, so the bytes
are not expected to be reproducible across machines).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
THUMBNAIL = HERE / "aqua.png"
_DISTANCE_M, _AZIMUTH_DEG, _ELEVATION_DEG = 1.1, 150.0, -22.0


def render(width: int = 640, height: int = 512) -> np.ndarray:
    """RGB uint8 image of the robot in scene.xml."""
    sys.path.insert(0, str(HERE.parent.parent))  # the clone's aqua_sim, for its GL choice
    from aqua_sim.render import gl

    if gl.ensure_backend() is None:
        raise SystemExit(gl.gl_unavailable_message(None))
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(HERE / "scene.xml"))
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        camera = mujoco.MjvCamera()
        camera.lookat[:] = data.body("hull").xpos
        camera.distance, camera.azimuth, camera.elevation = _DISTANCE_M, _AZIMUTH_DEG, _ELEVATION_DEG
        renderer.update_scene(data, camera=camera)
        return renderer.render()


def main(path: Path = THUMBNAIL) -> Path:
    import cv2

    rgb = render()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.png")
    if not cv2.imwrite(str(tmp), rgb[..., ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise SystemExit(f"could not write {path}")
    os.replace(tmp, path)
    return path


if __name__ == "__main__":
    print(main())
