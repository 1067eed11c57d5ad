# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: U-TURN
index: 10
type: D
description: Roll 80 deg and make a 180 deg turn while unrolling.
paper_duration_s: 4.22
segments:
  - {duration: 1.1, roll: 80, note: bank hard}
  - {duration: 3.12, roll: -80, yaw: 180, surge: 30, note: turn around while unrolling}
