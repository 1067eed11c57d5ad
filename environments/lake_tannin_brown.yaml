# Bog lake stained brown by tannins: very short visibility. Held out for testing.
family: lake
split: test
description: Tannin-stained bog lake, brown water, soft mud, sunken branches.
start_depth_m: 2.0
arena:
  floor_depth_m: 6.0
  half_size_m: [40, 40]
  floor_texture: mud
  floor_tint: [0.8, 0.7, 0.55]
  floor_texture_size_m: 4.0
objects:
  - {kind: debris, count: [6, 14], size_m: [0.3, 1.0], colour: [0.3, 0.22, 0.14]}
  - {kind: plant, count: [8, 16], size_m: [0.3, 0.8], colour: [0.3, 0.35, 0.1]}
water:
  density_kg_m3: 997.4
  current_speed_m_s: 0.04
  current_azimuth_deg: 60
  drag_scale: 1.25
visibility:
  jerlov_type: 9C
  turbidity_scale: 1.8
  b_inf: [0.3, 0.24, 0.1]
  backscatter_ratio: 1.1
  marine_snow_per_m3: 70
robot:
  colour: yellow
light:
  sun_azimuth_deg: 140
  sun_elevation_deg: 40
  intensity: 0.8
  ambient: 0.3
  caustics: 0.05
camera:
  distance_m: [1.5, 3.0]
  viewpoints: [head_on, side, oblique]
  fovy_deg: 44
sensor:
  read_noise: 0.01
  shot_noise: 0.02
  blur_px: 0.9
