# Angles in degrees, increments of the target attitude (REP 103 body axes: +roll lowers the
# right side, +pitch lowers the nose, +yaw turns the nose left). surge / heave in % of maximum
# (surge along the body's x axis, heave along the world vertical, + up). See README.md.
name: BATTERY LOW
index: 1
type: I/C
description: Roll 360 deg twice while moving down vertically.
paper_duration_s: 4.28
segments:
  - repeat: 2
    segments:
      - {duration: 2.14, roll: 360, heave: -60, ramp: 0.2, note: full roll while sinking}
