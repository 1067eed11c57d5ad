# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: STOP
index: 13
type: CC
description: Yaw 360 deg twice before stopping.
paper_duration_s: 6.52
segments:
  - {duration: 5.6, yaw: 720, ramp: 0.15, note: two full turns}
  - {duration: 0.92, note: stop}
