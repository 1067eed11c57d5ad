# Seagrass meadow behind the reef: shallow, bright, clumps of grass.
family: reef
split: train
description: Shallow seagrass meadow behind the reef, bright light.
start_depth_m: 3.0
arena:
  floor_depth_m: 8.0
  half_size_m: [60, 60]
  floor_texture: seagrass
  floor_tint: [0.95, 1.0, 0.9]
  floor_texture_size_m: 2.5
objects:
  - {kind: plant, count: [40, 70], size_m: [0.2, 0.7], colour: [0.25, 0.5, 0.15]}
  - {kind: coral, count: [5, 10], size_m: [0.3, 0.8], colour: [0.7, 0.6, 0.5]}
water:
  density_kg_m3: 1023.0
  viscosity_pa_s: 0.00095
  current_speed_m_s: 0.08
  current_azimuth_deg: -60
  current_gust_m_s: 0.05
  current_period_s: 9
  drag_scale: 1.05
visibility:
  jerlov_type: IB
  turbidity_scale: 1.1
  b_inf: [0.1, 0.42, 0.55]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 30
robot:
  colour: orange
light:
  sun_azimuth_deg: 150
  sun_elevation_deg: 70
  intensity: 1.1
  ambient: 0.35
  caustics: 0.6
  caustic_size_m: 0.8
camera:
  distance_m: [1.5, 4.0]
  viewpoints: [head_on, side, behind, above]
  fovy_deg: 46
