# Weed bed on algae-covered stones: dense plants, murky green light.
family: lake
split: train
description: Dense weed bed on algae-covered stones, murky green water.
start_depth_m: 2.5
arena:
  floor_depth_m: 7.0
  half_size_m: [40, 40]
  floor_texture: algae_rock
  floor_tint: [0.85, 0.95, 0.8]
  floor_texture_size_m: 3.5
objects:
  - {kind: plant, count: [40, 60], size_m: [0.5, 1.5], colour: [0.25, 0.5, 0.15]}
  - {kind: rock, count: [5, 15], size_m: [0.3, 1.5], colour: [0.35, 0.37, 0.3]}
water:
  density_kg_m3: 998.5
  current_speed_m_s: 0.01
  drag_scale: 1.3
visibility:
  jerlov_type: 5C
  turbidity_scale: 1.2
  b_inf: [0.18, 0.32, 0.15]
  backscatter_ratio: 1.1
  marine_snow_per_m3: 50
robot:
  colour: blue
light:
  sun_azimuth_deg: 100
  sun_elevation_deg: 45
  intensity: 0.75
  ambient: 0.3
  caustics: 0.15
camera:
  distance_m: [1.5, 3.5]
  viewpoints: [head_on, side, oblique]
  fovy_deg: 42
