# The built-in pipeline of `mfpipe render` with no arguments: a treemap-like city of 300 boxes
# with all four progressive effects, lit from the south-west.
scene:
  layers:
    - type: generated
      count: 300
      seed: 7
      lot_size: 10
      height_range: [2, 45]
      colormap: viridis
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 3
  camera:
    fov: 30
    elevation: 38
effects:
  - type: antialiasing
  - type: depth_of_field
    coc: 0.006
  - type: ssao                # radius auto: 4 % of the city's 300 m diagonal (12 m)
    samples_per_frame: 8
  - type: soft_shadows
    map_size: 2048
    bias: 0.15
frames: 64
output:
  size: [960, 540]
  path: render.png
