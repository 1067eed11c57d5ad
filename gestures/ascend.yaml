# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: ASCEND
index: 3
type: D
description: Pitch up 90 deg vertically and go up.
paper_duration_s: 3.18
segments:
  - {duration: 1.3, pitch: -90, surge: 20, note: nose up to vertical}
  - {duration: 1.88, surge: 80, note: swim up}
