# Open sandy shelf: rippled sand, scattered rocks and litter, blue-green oceanic water.
family: ocean
split: train
description: Sandy continental shelf, rippled sand, scattered rocks, blue-green water.
start_depth_m: 6.0
arena:
  floor_depth_m: 14.0
  half_size_m: [80, 80]
  floor_texture: sand_ripples
  floor_tint: [0.95, 0.95, 0.9]
  floor_texture_size_m: 4.0
objects:
  - {kind: rock, count: [5, 12], size_m: [0.3, 1.8], colour: [0.45, 0.42, 0.36]}
  - {kind: debris, count: [2, 6], size_m: [0.2, 1.0], colour: [0.4, 0.38, 0.3]}
water:
  density_kg_m3: 1025.0
  viscosity_pa_s: 0.00108
  current_speed_m_s: 0.1
  current_azimuth_deg: -100
  current_gust_m_s: 0.05
  current_period_s: 15
  drag_scale: 1.0
visibility:
  jerlov_type: II
  turbidity_scale: 1.0
  b_inf: [0.05, 0.32, 0.42]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 30
robot:
  colour: yellow
light:
  sun_azimuth_deg: 60
  sun_elevation_deg: 65
  intensity: 0.95
  ambient: 0.3
  caustics: 0.25
  caustic_size_m: 1.2
camera:
  distance_m: [2.0, 5.0]
  viewpoints: [head_on, side, oblique, behind, above]
  fovy_deg: 44
