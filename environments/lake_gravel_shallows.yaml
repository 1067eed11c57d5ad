# Shallow lake margin: gravel bed in sunlight, a few stones and weeds.
family: lake
split: train
description: Shallow gravel lake margin in sunlight, stones and weeds.
start_depth_m: 1.5
arena:
  floor_depth_m: 5.0
  half_size_m: [45, 45]
  floor_texture: gravel
  floor_tint: [0.95, 0.9, 0.8]
  floor_texture_size_m: 2.5
objects:
  - {kind: rock, count: [10, 25], size_m: [0.2, 1.2], colour: [0.45, 0.42, 0.38]}
  - {kind: plant, count: [10, 25], size_m: [0.3, 0.9], colour: [0.3, 0.45, 0.15]}
water:
  density_kg_m3: 998.8
  current_speed_m_s: 0.06
  current_azimuth_deg: -70
  current_gust_m_s: 0.03
  drag_scale: 1.0
visibility:
  jerlov_type: 5C
  turbidity_scale: 0.8
  b_inf: [0.25, 0.4, 0.25]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 25
robot:
  colour: red
light:
  sun_azimuth_deg: 20
  sun_elevation_deg: 70
  intensity: 0.95
  ambient: 0.35
  caustics: 0.35
  caustic_size_m: 0.8
camera:
  distance_m: [1.5, 4.0]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 46
