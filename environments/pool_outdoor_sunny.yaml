# Outdoor pool at noon: strong sun, bright dancing caustics on the floor. Held out for testing.
family: pool
split: test
description: Outdoor pool in strong sun, bright caustics on pale tiles.
start_depth_m: 1.5
arena:
  floor_depth_m: 4.5
  half_size_m: [15.0, 9.0]
  walls: true
  floor_texture: pool_tiles
  floor_tint: [0.7, 0.9, 1.0]
  floor_texture_size_m: 1.2
  wall_texture: mosaic_tiles
  wall_tint: [0.8, 0.95, 1.0]
  wall_texture_size_m: 1.5
objects:
  - {kind: lane_rope, count: [3, 4], size_m: [0.1, 0.14], colour: [0.95, 0.85, 0.2]}
  - {kind: debris, count: [0, 3], size_m: [0.05, 0.2], colour: [0.3, 0.5, 0.2]}
water:
  density_kg_m3: 998.0
  current_speed_m_s: 0.01
  current_azimuth_deg: -45
visibility:
  jerlov_type: IA
  turbidity_scale: 0.5
  b_inf: [0.4, 0.75, 0.82]
  backscatter_ratio: 0.9
  marine_snow_per_m3: 1.0
robot:
  colour: orange
light:
  sun_azimuth_deg: 160
  sun_elevation_deg: 60
  intensity: 1.05
  ambient: 0.4
  caustics: 0.8
  caustic_size_m: 0.5
camera:
  distance_m: [1.5, 4.0]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 44
sensor:
  read_noise: 0.004
  shot_noise: 0.008
  blur_px: 0.4
