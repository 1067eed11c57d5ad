# Deep diving well: tiles all the way down, robot mid-water, seen from above as often as not.
family: pool
split: train
description: 8 m deep diving well, mosaic walls and floor, robot mid-water.
start_depth_m: 3.0
arena:
  floor_depth_m: 8.0
  half_size_m: [10.0, 10.0]
  walls: true
  floor_texture: mosaic_tiles
  floor_tint: [0.7, 0.85, 0.9]
  floor_texture_size_m: 1.0
  wall_texture: mosaic_tiles
  wall_tint: [0.75, 0.9, 0.95]
  wall_texture_size_m: 1.0
objects:
  - {kind: debris, count: [1, 3], size_m: [0.05, 0.3], colour: [0.8, 0.8, 0.75]}
water:
  density_kg_m3: 997.8
  drag_scale: 0.95
visibility:
  jerlov_type: IB
  turbidity_scale: 0.8
  b_inf: [0.25, 0.58, 0.75]
  backscatter_ratio: 0.8
  marine_snow_per_m3: 2.0
robot:
  colour: white
light:
  sun_azimuth_deg: -30
  sun_elevation_deg: 80
  intensity: 0.75
  ambient: 0.35
  caustics: 0.4
camera:
  distance_m: [2.0, 4.5]
  viewpoints: [oblique, above, side]
  fovy_deg: 44
sensor:
  read_noise: 0.006
  shot_noise: 0.012
  blur_px: 0.6
