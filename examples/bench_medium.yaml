# The paper's medium benchmark scene: a generated, treemap-like city of 6693 boxes (8 vertices and
# 12 triangles each), the same scene benchmarks/ times (seed 1); every building's lot is about
# 10 world units wide, so the effect settings below suit all three sizes.
scene:
  layers:
    - type: generated
      count: 6693
      seed: 1
      lot_size: 10
      height_range: [2, 60]
      colormap: viridis
  ground:
    margin: 0.08
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 2
  camera:
    fov: 30
    elevation: 40
effects:
  - type: antialiasing
  - type: ssao
    radius: 6
  - type: soft_shadows
    map_size: 4096
    bias: 0.15
  - type: depth_of_field
    coc: 0.005
frames: 64
output:
  size: [960, 540]
  path: bench_medium.png
