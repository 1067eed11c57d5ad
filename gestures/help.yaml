# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: HELP
index: 11
type: I/C
description: Roll 45 deg, circle in a small loop twice.
paper_duration_s: 19.95
segments:
  - {duration: 1.0, roll: 45, note: bank}
  - {duration: 17.95, yaw: 720, surge: 40, ramp: 0.1, note: two small circles}
  - {duration: 1.0, roll: -45, note: level}
