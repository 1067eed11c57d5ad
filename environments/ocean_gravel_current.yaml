# Tidal channel: gravel bed swept by a strong current. Held out for testing.
family: ocean
split: test
description: Tidal channel, gravel bed, strong cross current, clear-ish water.
start_depth_m: 5.0
arena:
  floor_depth_m: 12.0
  half_size_m: [60, 60]
  floor_texture: gravel
  floor_tint: [0.9, 0.9, 0.85]
  floor_texture_size_m: 3.0
objects:
  - {kind: rock, count: [10, 20], size_m: [0.4, 2.0], colour: [0.42, 0.4, 0.36]}
  - {kind: plant, count: [10, 20], size_m: [0.2, 0.6], colour: [0.35, 0.4, 0.15]}
water:
  density_kg_m3: 1024.0
  viscosity_pa_s: 0.00108
  current_speed_m_s: 0.22
  current_azimuth_deg: -110
  current_elevation_deg: -3
  current_gust_m_s: 0.06
  current_period_s: 10
  drag_scale: 1.05
visibility:
  jerlov_type: II
  turbidity_scale: 1.2
  b_inf: [0.06, 0.3, 0.38]
  backscatter_ratio: 1.1
  marine_snow_per_m3: 120
robot:
  colour: red
light:
  sun_azimuth_deg: 90
  sun_elevation_deg: 55
  intensity: 0.85
  ambient: 0.3
  caustics: 0.2
camera:
  distance_m: [1.5, 4.5]
  viewpoints: [head_on, side, oblique, behind]
  fovy_deg: 46
  drift_m: 0.2
  bob_m: 0.08
  jitter_deg: 1.2
