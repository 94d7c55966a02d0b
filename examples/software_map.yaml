# A software map of this project's own source tree (the folder above examples/): one box per
# file on plinths for the folders, footprint by line count, height by file size in bytes
# (square-root scale), colour by file extension: code files are blocks, data files with long
# lines (the GeoJSON) thin towers. Hidden names, caches and build outputs are
# left out (see `exclude`).
scene:
  layers:
    - type: treemap
      source:
        type: directory
        path: ..
        exclude: [".*", "__pycache__", "*.pyc", "*.egg-info", "*.png", "*.exr", "*.tif"]
      layout: squarified
      area: lines
      height:
        field: size
        scale: sqrt
        range: [0.3, 25]
      color:
        field: extension
        colormap: categorical
      size: [100, 100]
      padding: 1.6
      level_height: 1.2
  ground:
    margin: 0.08
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 2
  camera:
    fov: 30
    azimuth: -60
    elevation: 42
effects:
  - type: antialiasing
  - type: ssao
    radius: 3
  - type: soft_shadows
    map_size: 4096
    bias: 0.1
  - type: depth_of_field
    coc: 0.006
frames: 64
output:
  size: [960, 540]
  path: software_map.png
