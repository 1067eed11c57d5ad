# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: FOLLOW ME
index: 5
type: D
description: >-
  Pitch and yaw 35 deg to the right, come back; do this twice, then roll 45 deg, make a
  180 deg turn while unrolling, and go forward.
paper_duration_s: 6.93
segments:
  - repeat: 2
    segments:
      - {duration: 0.75, pitch: -35, yaw: -35, note: point up and to the right}
      - {duration: 0.75, pitch: 35, yaw: 35, note: come back}
  - {duration: 0.7, roll: 45, note: bank}
  - {duration: 2.0, roll: -45, yaw: 180, note: turn around while unrolling}
  - {duration: 1.23, surge: 70, note: lead the way}
