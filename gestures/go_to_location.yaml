# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: GO TO LOCATION
index: 9
type: D
description: Roll 45 deg, move forward and backward twice, then go to a location.
paper_duration_s: 7.48
segments:
  - {duration: 0.8, roll: 45, note: bank}
  - repeat: 2
    segments:
      - {duration: 1.0, surge: 60, note: forward}
      - {duration: 1.0, surge: -60, note: backward}
  - {duration: 0.6, roll: -45, note: level}
  - {duration: 2.08, surge: 80, note: go}
