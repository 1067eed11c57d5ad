# Industrial test tank: bare concrete, a little silt, dim hall lighting.
family: pool
split: train
description: Concrete robotics test tank, slightly silty, dim overhead lights.
start_depth_m: 2.0
arena:
  floor_depth_m: 6.0
  half_size_m: [12.0, 8.0]
  walls: true
  floor_texture: concrete
  floor_tint: [0.75, 0.8, 0.8]
  floor_texture_size_m: 3.0
  wall_texture: concrete
  wall_tint: [0.7, 0.75, 0.78]
  wall_texture_size_m: 3.5
objects:
  - {kind: debris, count: [3, 6], size_m: [0.1, 0.4], colour: [0.35, 0.3, 0.25]}
water:
  density_kg_m3: 998.5
  current_speed_m_s: 0.03
  current_azimuth_deg: -160
  drag_scale: 1.15
visibility:
  jerlov_type: IB
  turbidity_scale: 1.5
  b_inf: [0.3, 0.55, 0.58]
  backscatter_ratio: 1.2
  marine_snow_per_m3: 4.0
robot:
  colour: grey
light:
  sun_azimuth_deg: 0
  sun_elevation_deg: 85
  intensity: 0.55
  ambient: 0.25
  caustics: 0.0
camera:
  distance_m: [1.5, 4.0]
  viewpoints: [head_on, side, oblique]
  fovy_deg: 40
  drift_m: 0.12
sensor:
  read_noise: 0.012
  shot_noise: 0.02
  blur_px: 0.8
