# Temperate kelp forest over rock: green coastal water.
family: ocean
split: train
description: Kelp forest on a rocky reef, green coastal water, gentle surge.
start_depth_m: 5.0
arena:
  floor_depth_m: 12.0
  half_size_m: [60, 60]
  floor_texture: rock
  floor_tint: [0.8, 0.85, 0.75]
  floor_texture_size_m: 5.0
objects:
  - {kind: kelp, count: [40, 60], size_m: [6.0, 11.0], colour: [0.35, 0.32, 0.1]}
  - {kind: rock, count: [15, 30], size_m: [0.4, 2.4], colour: [0.4, 0.38, 0.33]}
water:
  density_kg_m3: 1024
  current_speed_m_s: 0.08
  current_azimuth_deg: 40
  current_gust_m_s: 0.06
  current_period_s: 12
  drag_scale: 1.1
visibility:
  jerlov_type: 1C
  turbidity_scale: 1.0
  b_inf: [0.12, 0.33, 0.3]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 60
robot:
  colour: orange
light:
  sun_azimuth_deg: -60
  sun_elevation_deg: 55
  intensity: 0.8
  ambient: 0.3
  caustics: 0.3
camera:
  distance_m: [2.0, 4.5]
  viewpoints: [head_on, side, behind, oblique]
