# Competition pool: blue mosaic floor, lane lines and float ropes, shallow start.
family: pool
split: train
description: 50 m competition pool, blue mosaic floor, six lanes with float ropes.
start_depth_m: 1.0
arena:
  floor_depth_m: 4.0
  half_size_m: [25.0, 12.5]
  walls: true
  floor_texture: mosaic_tiles
  floor_tint: [0.8, 0.9, 1.0]
  floor_texture_size_m: 1.5
  wall_texture: pool_tiles
  wall_tint: [0.75, 0.88, 0.95]
  wall_texture_size_m: 2.5
objects:
  - {kind: lane_line, count: [8, 8], size_m: [0.25, 0.25], colour: [0.03, 0.06, 0.25]}
  - {kind: lane_rope, count: [7, 7], size_m: [0.12, 0.12], colour: [0.2, 0.35, 0.9]}
water:
  density_kg_m3: 997.2
  current_speed_m_s: 0.02
  current_azimuth_deg: 90
  drag_scale: 1.0
visibility:
  jerlov_type: IA
  turbidity_scale: 0.7
  b_inf: [0.3, 0.62, 0.8]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 0.5
robot:
  colour: blue
light:
  sun_azimuth_deg: 120
  sun_elevation_deg: 65
  intensity: 0.9
  ambient: 0.3
  caustics: 0.5
  caustic_size_m: 0.6
camera:
  distance_m: [1.5, 3.5]
  viewpoints: [head_on, side, behind]
  fovy_deg: 48
  drift_m: 0.06
  bob_m: 0.03
sensor:
  read_noise: 0.005
  shot_noise: 0.01
  blur_px: 0.5
