# Estuary mouth: brackish, sediment-laden water, almost no visibility. Held out for testing.
family: ocean
split: test
description: Brackish estuary mouth, sediment-laden water, mud and litter.
start_depth_m: 2.0
arena:
  floor_depth_m: 6.0
  half_size_m: [50, 50]
  floor_texture: mud
  floor_tint: [0.9, 0.85, 0.7]
  floor_texture_size_m: 4.0
objects:
  - {kind: debris, count: [6, 12], size_m: [0.2, 1.0], colour: [0.35, 0.3, 0.22]}
water:
  density_kg_m3: 1008.0
  viscosity_pa_s: 0.00104
  current_speed_m_s: 0.18
  current_azimuth_deg: -20
  current_gust_m_s: 0.08
  current_period_s: 25
  drag_scale: 1.35
visibility:
  jerlov_type: 9C
  turbidity_scale: 2.0
  b_inf: [0.28, 0.32, 0.2]
  backscatter_ratio: 1.2
  marine_snow_per_m3: 180
robot:
  colour: yellow
light:
  sun_azimuth_deg: -160
  sun_elevation_deg: 45
  intensity: 0.8
  ambient: 0.3
  caustics: 0.0
camera:
  distance_m: [1.5, 3.0]
  viewpoints: [head_on, side, oblique]
  fovy_deg: 44
sensor:
  read_noise: 0.012
  shot_noise: 0.02
  blur_px: 1.1
