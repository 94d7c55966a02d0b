# The built-in city under evening haze: fog (depth cueing) blends each surface towards the
# sky's colour by its distance from the eye, so the far blocks fade and the depth reads at a
# glance. start and density are auto: the fog begins at the city's nearest view depth and the
# farthest blocks are half fog.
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
  background: "#c9d3dc"
effects:
  - type: antialiasing
  - type: ssao
  - type: soft_shadows
    map_size: 2048
    bias: 0.15
  - type: fog
frames: 32
output:
  size: [960, 540]
  path: foggy_city.png
