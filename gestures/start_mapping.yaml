# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: START MAPPING
index: 8
type: I/C
description: Yaw 360 deg while pitching up and down.
paper_duration_s: 4.32
segments:
  - {duration: 2.16, yaw: 180, pitch: -30, ramp: 0.3, note: turn while pitching up}
  - {duration: 2.16, yaw: 180, pitch: 30, ramp: 0.3, note: finish the turn pitching down}
