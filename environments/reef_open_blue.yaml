# Open ocean, the "ready-made ocean scene": nothing but clear blue water in every direction.
family: reef
split: train
description: Open ocean, clearest water, no floor in sight.
start_depth_m: 8.0
arena:
  floor_depth_m: 60.0
  half_size_m: [100, 100]
  floor_texture: sand
  floor_tint: [0.9, 0.9, 0.85]
  floor_texture_size_m: 10.0
water:
  density_kg_m3: 1027.0
  viscosity_pa_s: 0.00097
  current_speed_m_s: 0.15
  current_azimuth_deg: 45
  current_gust_m_s: 0.1
  current_period_s: 30
  drag_scale: 1.0
visibility:
  jerlov_type: I
  turbidity_scale: 1.0
  b_inf: [0.02, 0.3, 0.62]
  backscatter_ratio: 0.8
  veil_gradient: 0.5
  marine_snow_per_m3: 10
robot:
  colour: white
light:
  sun_azimuth_deg: 30
  sun_elevation_deg: 80
  intensity: 1.0
  ambient: 0.35
  caustics: 0.15
  caustic_size_m: 1.5
camera:
  distance_m: [2.0, 5.0]
  viewpoints: [head_on, side, oblique, behind, above]
  fovy_deg: 44
