# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: "YES"
index: 15
type: CC
description: Pitch down and up twice.
paper_duration_s: 4.26
segments:
  - repeat: 2
    segments:
      - {duration: 0.5, pitch: 25, note: nose down}
      - {duration: 1.0, pitch: -50, note: nose up}
      - {duration: 0.5, pitch: 25, note: level}
  - {duration: 0.26, note: hold}
