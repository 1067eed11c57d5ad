# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: START COMMUNICATION
index: 2
type: CC
description: Roll, pitch and yaw 45 deg at the same time, twice.
paper_duration_s: 16.71
segments:
  - repeat: 2
    segments:
      - {duration: 2.6, roll: 45, pitch: -45, yaw: 45, note: all three axes together}
      - {duration: 1.2, note: hold}
      - {duration: 2.6, roll: -45, pitch: 45, yaw: -45, note: back}
      - {duration: 1.955, note: hold}
