# Harbour basin: silt, mooring debris and old pipes in murky coastal water.
family: ocean
split: train
description: Harbour basin, silty mud, mooring debris and pipes, murky water.
start_depth_m: 3.0
arena:
  floor_depth_m: 9.0
  half_size_m: [60, 60]
  floor_texture: mud
  floor_tint: [0.85, 0.85, 0.8]
  floor_texture_size_m: 5.0
objects:
  - {kind: debris, count: [15, 25], size_m: [0.2, 1.4], colour: [0.35, 0.3, 0.25]}
  - {kind: pipe, count: [2, 4], size_m: [0.4, 1.0], colour: [0.3, 0.28, 0.25]}
water:
  density_kg_m3: 1018.0
  viscosity_pa_s: 0.00106
  current_speed_m_s: 0.05
  current_azimuth_deg: 30
  drag_scale: 1.3
visibility:
  jerlov_type: 7C
  turbidity_scale: 1.0
  b_inf: [0.2, 0.33, 0.28]
  backscatter_ratio: 1.3
  marine_snow_per_m3: 150
robot:
  colour: white
light:
  sun_azimuth_deg: -150
  sun_elevation_deg: 35
  intensity: 0.6
  ambient: 0.25
  caustics: 0.0
camera:
  distance_m: [1.5, 3.5]
  viewpoints: [head_on, side, oblique]
  fovy_deg: 44
sensor:
  read_noise: 0.012
  shot_noise: 0.022
  blur_px: 1.0
