# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: COLLECT DATA
index: 7
type: I/C
description: Pitch and yaw 45 deg to the right, come back, the same to the left; twice.
paper_duration_s: 8.32
segments:
  - repeat: 2
    segments:
      - {duration: 1.0, pitch: -45, yaw: -45, note: up and to the right}
      - {duration: 1.08, pitch: 45, yaw: 45, note: back}
      - {duration: 1.0, pitch: -45, yaw: 45, note: up and to the left}
      - {duration: 1.08, pitch: 45, yaw: -45, note: back}
