# Reservoir near a water intake: pebble bed, intake pipes and dumped debris, silty.
family: lake
split: train
description: Reservoir intake, pebble bed, pipes and debris, silty water.
start_depth_m: 3.0
arena:
  floor_depth_m: 12.0
  half_size_m: [60, 60]
  floor_texture: pebbles
  floor_tint: [0.85, 0.85, 0.8]
  floor_texture_size_m: 3.0
objects:
  - {kind: pipe, count: [3, 5], size_m: [0.4, 0.8], colour: [0.45, 0.4, 0.35]}
  - {kind: debris, count: [8, 18], size_m: [0.2, 1.0], colour: [0.4, 0.35, 0.3]}
  - {kind: rock, count: [5, 10], size_m: [0.3, 1.5], colour: [0.4, 0.38, 0.35]}
water:
  density_kg_m3: 999.2
  current_speed_m_s: 0.12
  current_azimuth_deg: 180
  current_elevation_deg: -5
  drag_scale: 1.1
visibility:
  jerlov_type: 7C
  turbidity_scale: 0.9
  b_inf: [0.22, 0.3, 0.2]
  backscatter_ratio: 1.3
  marine_snow_per_m3: 110
robot:
  colour: grey
light:
  sun_azimuth_deg: -20
  sun_elevation_deg: 35
  intensity: 0.6
  ambient: 0.25
  caustics: 0.0
camera:
  distance_m: [1.5, 3.0]
  viewpoints: [head_on, side, behind, oblique]
  fovy_deg: 44
sensor:
  read_noise: 0.012
  shot_noise: 0.02
  blur_px: 1.0
