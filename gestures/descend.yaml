# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: DESCEND
index: 4
type: D
description: Pitch down 90 deg vertically and go down.
paper_duration_s: 3.28
segments:
  - {duration: 1.3, pitch: 90, surge: 20, note: nose down to vertical}
  - {duration: 1.98, surge: 80, note: swim down}
