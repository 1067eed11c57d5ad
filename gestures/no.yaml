# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: "NO"
index: 14
type: CC
description: Yaw left and right twice.
paper_duration_s: 4.31
segments:
  - repeat: 2
    segments:
      - {duration: 0.55, yaw: 25, note: left}
      - {duration: 1.0, yaw: -50, note: right}
      - {duration: 0.55, yaw: 25, note: centre}
  - {duration: 0.11, note: hold}
