# Pipeline inspection site: a pipe run on sand, clear oceanic water at depth.
family: ocean
split: train
description: Subsea pipeline on sand, deeper clear oceanic water, dim light.
start_depth_m: 8.0
arena:
  floor_depth_m: 16.0
  half_size_m: [80, 80]
  floor_texture: sand
  floor_tint: [0.9, 0.9, 0.85]
  floor_texture_size_m: 6.0
objects:
  - {kind: pipe, count: [3, 6], size_m: [0.6, 1.2], colour: [0.55, 0.5, 0.4]}
  - {kind: debris, count: [2, 6], size_m: [0.2, 0.8], colour: [0.5, 0.45, 0.35]}
water:
  density_kg_m3: 1026.0
  viscosity_pa_s: 0.00109
  current_speed_m_s: 0.12
  current_azimuth_deg: 135
  current_elevation_deg: 5
  drag_scale: 1.2
visibility:
  jerlov_type: III
  turbidity_scale: 1.0
  b_inf: [0.04, 0.25, 0.35]
  backscatter_ratio: 0.9
  marine_snow_per_m3: 40
robot:
  colour: green
light:
  sun_azimuth_deg: -40
  sun_elevation_deg: 70
  intensity: 0.7
  ambient: 0.25
  caustics: 0.05
camera:
  distance_m: [2.0, 5.0]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 44
