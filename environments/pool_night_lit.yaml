# The training pool at night: underwater lamps only, no sun, no caustics.
family: pool
split: train
description: Pool at night, weak lamp light, dark corners.
start_depth_m: 1.5
arena:
  floor_depth_m: 4.5
  half_size_m: [12.5, 8.0]
  walls: true
  floor_texture: pool_tiles
  floor_tint: [0.7, 0.8, 0.9]
  floor_texture_size_m: 2.0
  wall_texture: pool_tiles
  wall_tint: [0.65, 0.75, 0.85]
  wall_texture_size_m: 2.0
objects:
  - {kind: lane_line, count: [4, 4], size_m: [0.22, 0.22], colour: [0.05, 0.05, 0.25]}
water:
  density_kg_m3: 997.6
visibility:
  jerlov_type: I
  turbidity_scale: 0.9
  b_inf: [0.2, 0.5, 0.6]
  backscatter_ratio: 0.7
  veil_gradient: 0.1
robot:
  colour: red
light:
  sun_azimuth_deg: 45
  sun_elevation_deg: 70
  intensity: 0.25
  ambient: 0.12
  caustics: 0.0
camera:
  distance_m: [1.5, 3.0]
  viewpoints: [head_on, side, oblique, behind]
  fovy_deg: 44
sensor:
  read_noise: 0.02
  shot_noise: 0.03
  blur_px: 0.7
