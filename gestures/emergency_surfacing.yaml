# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum.
name: EMERGENCY SURFACING
index: 12
type: D
description: Pitch up 90 deg and roll 360 deg twice.
paper_duration_s: 3.46
segments:
  - {duration: 1.0, pitch: -90, surge: 30, note: nose up}
  - {duration: 2.46, roll: 720, surge: 60, ramp: 0.15, note: two full rolls on the way up}
