# Flooded quarry: clear for fresh water, rock benches and boulders.
family: lake
split: train
description: Flooded quarry, rock floor and boulders, clear fresh water.
start_depth_m: 4.0
arena:
  floor_depth_m: 14.0
  half_size_m: [50, 50]
  floor_texture: rock
  floor_tint: [0.85, 0.85, 0.8]
  floor_texture_size_m: 6.0
objects:
  - {kind: rock, count: [20, 35], size_m: [0.5, 2.5], colour: [0.5, 0.48, 0.44]}
  - {kind: debris, count: [2, 5], size_m: [0.3, 1.0], colour: [0.45, 0.35, 0.25]}
water:
  density_kg_m3: 999.0
  current_speed_m_s: 0.02
  current_azimuth_deg: 10
  drag_scale: 1.0
visibility:
  jerlov_type: 3C
  turbidity_scale: 0.8
  b_inf: [0.18, 0.38, 0.3]
  backscatter_ratio: 0.9
  marine_snow_per_m3: 15
robot:
  colour: yellow
light:
  sun_azimuth_deg: 80
  sun_elevation_deg: 60
  intensity: 0.85
  ambient: 0.3
  caustics: 0.2
camera:
  distance_m: [2.0, 5.0]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 44
