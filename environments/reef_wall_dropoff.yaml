# Reef wall: the robot hovers beside the drop-off, far above a deep floor.
family: reef
split: train
description: Reef drop-off, robot in blue water far above the floor.
start_depth_m: 10.0
arena:
  floor_depth_m: 45.0
  half_size_m: [80, 80]
  floor_texture: rock
  floor_tint: [0.85, 0.85, 0.8]
  floor_texture_size_m: 8.0
objects:
  - {kind: coral, count: [10, 20], size_m: [0.6, 1.8], colour: [0.7, 0.4, 0.4]}
water:
  density_kg_m3: 1025.5
  viscosity_pa_s: 0.00096
  current_speed_m_s: 0.2
  current_azimuth_deg: 170
  current_elevation_deg: 10
  drag_scale: 1.0
visibility:
  jerlov_type: II
  turbidity_scale: 0.9
  b_inf: [0.03, 0.28, 0.5]
  backscatter_ratio: 0.8
  marine_snow_per_m3: 25
robot:
  colour: blue
light:
  sun_azimuth_deg: -90
  sun_elevation_deg: 60
  intensity: 0.9
  ambient: 0.3
  caustics: 0.0
camera:
  distance_m: [2.0, 5.0]
  viewpoints: [head_on, side, oblique, behind, above]
  fovy_deg: 44
