# A Voronoi map of 400 apartment listings (the paper's Figure 3, right): each listing's cell
# rises by its living space and is coloured by its asking price; the eight listings "price on
# request" are drawn in the neutral missing colour. Data: data/apartments.csv, written by
# data/make_apartments.py (seeded, synthetic). Coordinates are metres on a local grid.
scene:
  layers:
    - type: voronoi
      points:
        type: csv
        path: data/apartments.csv
        x: x
        y: y
      margin: 0.03
      gap: 8
      height:
        field: living_space
        range: [20, 260]
      color:
        field: price
        colormap: viridis
  ground:
    margin: 0.08
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 2
  camera:
    fov: 30
    azimuth: -65
    elevation: 42
effects:
  - type: antialiasing
  - type: ssao
    radius: 60
    bias: 1
  - type: soft_shadows
    map_size: 4096
    bias: 4
  - type: depth_of_field
    coc: 0.005
frames: 64
output:
  size: [960, 540]
  path: voronoi.png
