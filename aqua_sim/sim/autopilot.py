"""The autopilot's settings (``aqua_sim/sim/autopilot.yaml``): gains, limits, propulsion, trim.

The file sits beside the controller it tunes (``control.py``, ``thrust.py``) rather than with the
robot model in ``assets/aqua/``: the gains are tuned for this controller's structure (cascaded
quaternion PID, conditional integration, the torque feedforward) and for the hydrodynamic
model, so a change to either is a change to this file. The MJCF holds only what MuJoCo reads.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

from aqua_sim.config import dataclass_from_fields, load_yaml
from aqua_sim.sim.control import AttitudeGains, DepthGains
from aqua_sim.sim.thrust import FlipperParams

AUTOPILOT_YAML = Path(__file__).resolve().parent / "autopilot.yaml"


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Everything about the robot and its autopilot that is not the gesture or the water.

    The values live in ``aqua_sim/sim/autopilot.yaml``; see ``load_sim_config``.
    """

    control_period_max_s: float
    net_buoyancy_n: float  # buoyancy minus weight after trim
    # The flippers need time to turn their thrust around; the torque feedforward therefore uses
    # the gesture's angular acceleration this far ahead (the schedule is known in advance).
    feedforward_preview_s: float
    attitude: AttitudeGains
    depth: DepthGains
    flippers: FlipperParams
    physics_dt_max_s: float | None = None  # None: the MJCF timestep
    # Multiplies the hull's added mass and inertia (sim/added_mass.py); 0 turns them off.
    added_mass_scale: float = 1.0


@functools.lru_cache(maxsize=8)
def load_sim_config(path: Path | str = AUTOPILOT_YAML) -> SimConfig:
    """Reads and validates an autopilot file; errors name the file and the field."""
    f = load_yaml(path)
    sections = {"attitude": AttitudeGains, "depth": DepthGains, "flippers": FlipperParams}
    scalars = ("control_period_max_s", "net_buoyancy_n", "feedforward_preview_s")
    f.check_keys((*scalars, *sections), required=(*scalars, *sections))
    parts = {name: dataclass_from_fields(cls, f.sub(name)) for name, cls in sections.items()}
    config = SimConfig(
        control_period_max_s=f.number("control_period_max_s", positive=True, maximum=0.02),
        net_buoyancy_n=f.number("net_buoyancy_n", minimum=-50.0, maximum=50.0),
        feedforward_preview_s=f.number("feedforward_preview_s", minimum=0.0, maximum=0.5),
        **parts,
    )
    for name, part in parts.items():
        for field in dataclasses.fields(part):
            value = getattr(part, field.name)
            if min(value if isinstance(value, tuple) else (value,)) < 0.0:
                raise f.error(f"{name}.{field.name}", "must not be negative")
    if min(config.attitude.rate_limit_rad_s) <= 0.0:
        raise f.error("attitude.rate_limit_rad_s", "every axis needs a positive rate limit")
    return config


def rate_limits_deg_s() -> tuple[float, float, float]:
    """The largest body rates (roll, pitch, yaw; deg/s) the shipped autopilot asks for."""
    return tuple(math.degrees(r) for r in load_sim_config().attitude.rate_limit_rad_s)
