# Sand channel between coral heads: rippled white sand, very clear water.
family: reef
split: train
description: Sand channel between coral heads, rippled white sand, very clear water.
start_depth_m: 4.0
arena:
  floor_depth_m: 10.0
  half_size_m: [60, 60]
  floor_texture: sand_ripples
  floor_tint: [1.0, 1.0, 0.95]
  floor_texture_size_m: 3.0
objects:
  - {kind: coral, count: [15, 30], size_m: [0.5, 1.6], colour: [0.85, 0.7, 0.55]}
  - {kind: rock, count: [3, 8], size_m: [0.3, 1.2], colour: [0.55, 0.5, 0.45]}
  - {kind: debris, count: [0, 3], size_m: [0.1, 0.5], colour: [0.5, 0.45, 0.4]}
water:
  density_kg_m3: 1024.0
  viscosity_pa_s: 0.00095
  current_speed_m_s: 0.1
  current_azimuth_deg: -135
  drag_scale: 0.95
visibility:
  jerlov_type: I
  turbidity_scale: 1.2
  b_inf: [0.08, 0.45, 0.65]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 15
robot:
  colour: grey
light:
  sun_azimuth_deg: 110
  sun_elevation_deg: 65
  intensity: 1.1
  ambient: 0.35
  caustics: 0.55
camera:
  distance_m: [1.5, 4.5]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 44
