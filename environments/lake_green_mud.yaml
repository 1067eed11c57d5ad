# Eutrophic lake: green water over soft mud with weed and litter.
family: lake
split: train
description: Green eutrophic lake over mud, weeds and litter.
start_depth_m: 2.0
arena:
  floor_depth_m: 6.0
  half_size_m: [40, 40]
  floor_texture: mud
  floor_tint: [0.9, 0.95, 0.8]
  floor_texture_size_m: 4.0
objects:
  - {kind: plant, count: [20, 40], size_m: [0.4, 1.3], colour: [0.2, 0.4, 0.1]}
  - {kind: debris, count: [4, 10], size_m: [0.1, 0.6], colour: [0.3, 0.3, 0.3]}
water:
  density_kg_m3: 998.2
  current_speed_m_s: 0.03
  current_azimuth_deg: 150
  drag_scale: 1.2
visibility:
  jerlov_type: 7C
  turbidity_scale: 1.0
  b_inf: [0.2, 0.35, 0.12]
  backscatter_ratio: 1.2
  marine_snow_per_m3: 90
robot:
  colour: white
light:
  sun_azimuth_deg: -120
  sun_elevation_deg: 50
  intensity: 0.7
  ambient: 0.3
  caustics: 0.1
camera:
  distance_m: [1.5, 3.5]
  viewpoints: [head_on, side, behind]
  fovy_deg: 44
sensor:
  read_noise: 0.01
  shot_noise: 0.02
  blur_px: 0.9
