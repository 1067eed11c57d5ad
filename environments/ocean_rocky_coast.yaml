# Rocky coast: boulder field with low weed, green coastal water.
family: ocean
split: train
description: Rocky coastal boulder field with low weed, green coastal water.
start_depth_m: 4.0
arena:
  floor_depth_m: 10.0
  half_size_m: [60, 60]
  floor_texture: rock
  floor_tint: [0.8, 0.8, 0.75]
  floor_texture_size_m: 5.0
objects:
  - {kind: rock, count: [25, 40], size_m: [0.5, 2.5], colour: [0.38, 0.36, 0.32]}
  - {kind: plant, count: [20, 40], size_m: [0.2, 0.7], colour: [0.3, 0.4, 0.15]}
water:
  density_kg_m3: 1023.0
  viscosity_pa_s: 0.00107
  current_speed_m_s: 0.15
  current_azimuth_deg: 75
  current_gust_m_s: 0.1
  current_period_s: 8
  drag_scale: 1.1
visibility:
  jerlov_type: 3C
  turbidity_scale: 1.0
  b_inf: [0.1, 0.3, 0.28]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 70
robot:
  colour: black
light:
  sun_azimuth_deg: 10
  sun_elevation_deg: 50
  intensity: 0.9
  ambient: 0.3
  caustics: 0.3
camera:
  distance_m: [1.5, 4.0]
  viewpoints: [head_on, side, behind, above]
  fovy_deg: 48
