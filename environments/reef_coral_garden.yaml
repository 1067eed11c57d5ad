# Coral garden on rubble: many coral heads, clear tropical water.
family: reef
split: train
description: Coral garden on rubble, many coral heads, clear tropical water.
start_depth_m: 5.0
arena:
  floor_depth_m: 12.0
  half_size_m: [60, 60]
  floor_texture: coral_rubble
  floor_tint: [0.95, 0.95, 0.9]
  floor_texture_size_m: 3.0
objects:
  - {kind: coral, count: [30, 50], size_m: [0.4, 1.8], colour: [0.8, 0.5, 0.45]}
  - {kind: rock, count: [5, 10], size_m: [0.5, 2.0], colour: [0.5, 0.47, 0.42]}
water:
  density_kg_m3: 1024.5
  viscosity_pa_s: 0.00094
  current_speed_m_s: 0.06
  current_azimuth_deg: 20
  drag_scale: 1.0
visibility:
  jerlov_type: IA
  turbidity_scale: 1.0
  b_inf: [0.05, 0.38, 0.6]
  backscatter_ratio: 0.9
  marine_snow_per_m3: 20
robot:
  colour: yellow
light:
  sun_azimuth_deg: 70
  sun_elevation_deg: 75
  intensity: 1.0
  ambient: 0.35
  caustics: 0.5
  caustic_size_m: 1.0
camera:
  distance_m: [2.0, 5.0]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 44
