# Shallow fringing reef of the kind the Aqua is trialled on (Barbados). Held out for testing.
family: reef
split: test
description: Shallow fringing reef, coral heads on sand, bright caustics.
start_depth_m: 3.0
arena:
  floor_depth_m: 8.0
  half_size_m: [60, 60]
  floor_texture: sand
  floor_tint: [1.0, 0.98, 0.92]
  floor_texture_size_m: 3.0
objects:
  - {kind: coral, count: [20, 40], size_m: [0.4, 1.5], colour: [0.75, 0.55, 0.5]}
  - {kind: plant, count: [10, 25], size_m: [0.2, 0.6], colour: [0.3, 0.5, 0.2]}
  - {kind: rock, count: [4, 10], size_m: [0.3, 1.5], colour: [0.5, 0.46, 0.4]}
water:
  density_kg_m3: 1023.5
  viscosity_pa_s: 0.00093
  current_speed_m_s: 0.07
  current_azimuth_deg: 80
  current_gust_m_s: 0.07
  current_period_s: 7
  drag_scale: 1.1
visibility:
  jerlov_type: IA
  turbidity_scale: 1.3
  b_inf: [0.08, 0.42, 0.58]
  backscatter_ratio: 1.0
  marine_snow_per_m3: 35
robot:
  colour: yellow
light:
  sun_azimuth_deg: -10
  sun_elevation_deg: 70
  intensity: 1.1
  ambient: 0.35
  caustics: 0.7
  caustic_size_m: 0.7
camera:
  distance_m: [1.5, 4.0]
  viewpoints: [head_on, side, oblique, above]
  fovy_deg: 44
  drift_m: 0.15
  bob_m: 0.06
