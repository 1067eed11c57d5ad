# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: DANGER
index: 6
type: I/C
description: Yaw left and right thrice; then roll 45 deg, make a 180 deg turn while unrolling.
paper_duration_s: 7.44
segments:
  - repeat: 3
    segments:
      - {duration: 0.45, yaw: 20, note: left}
      - {duration: 0.9, yaw: -40, note: right}
      - {duration: 0.45, yaw: 20, note: centre}
  - {duration: 0.54, roll: 45, note: bank}
  - {duration: 1.5, roll: -45, yaw: 180, ramp: 0.3, note: turn away while unrolling}
