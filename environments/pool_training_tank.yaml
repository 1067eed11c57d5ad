# Indoor training pool: white tiles, lane lines, clear chlorinated fresh water.
family: pool
split: train
description: Indoor 25 m training pool, white tiles and lane lines, clear water.
start_depth_m: 1.8
arena:
  floor_depth_m: 5.0
  half_size_m: [12.5, 10.0]
  walls: true
  floor_texture: pool_tiles
  floor_tint: [0.85, 0.95, 1.0]
  floor_texture_size_m: 2.0
  wall_texture: pool_tiles
  wall_tint: [0.8, 0.92, 1.0]
  wall_texture_size_m: 2.0
objects:
  - {kind: lane_line, count: [6, 6], size_m: [0.25, 0.25], colour: [0.05, 0.08, 0.3]}
  - {kind: lane_rope, count: [5, 5], size_m: [0.1, 0.1], colour: [0.9, 0.2, 0.2]}
water:
  density_kg_m3: 997.5
  current_speed_m_s: 0.0
  drag_scale: 1.0
visibility:
  jerlov_type: I
  turbidity_scale: 0.6
  b_inf: [0.35, 0.7, 0.78]
  backscatter_ratio: 0.9
  marine_snow_per_m3: 1.0
robot:
  colour: yellow
light:
  sun_azimuth_deg: 30
  sun_elevation_deg: 75
  intensity: 0.8
  ambient: 0.35
  caustics: 0.6
  caustic_size_m: 0.7
camera:
  distance_m: [1.5, 4.0]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 44
  drift_m: 0.08
  bob_m: 0.04
  jitter_deg: 0.5
sensor:
  read_noise: 0.006
  shot_noise: 0.01
  blur_px: 0.5
