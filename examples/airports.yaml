# The 290 airports of Alaska, Hawaii and the US Pacific territories (vega_datasets' airports.csv,
# public domain data from ourairports.com; subset and sign fixes in data/SOURCES.md) as Voronoi
# cells within 250 km of an airport (data/airports-pacific-reach.geojson, written by
# data/make_airport_reach.py), coloured by state (grey: the three airports without one, in
# Palau, Yap and Tinian).
# The points run from Palau (134.5°E) across ±180° to the Alaska panhandle (130°W):
# projection auto centres a Lambert azimuthal equal-area map on the circular mean of their
# longitudes, so the map is one piece of the Pacific, not two halves of the world.
scene:
  layers:
    - type: voronoi
      points:
        type: csv
        path: data/airports-pacific.csv
        x: longitude
        y: latitude
      projection: auto
      boundary:
        path: data/airports-pacific-reach.geojson
      gap: 3000
      height: 40000
      color:
        field: state
        colormap: categorical
  ground:
    margin: 0.04
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 2
  camera:
    fov: 30
    azimuth: -90
    elevation: 60
effects:
  - type: antialiasing
  - type: ssao
    radius: 150000
    bias: 4000
  - type: soft_shadows
    map_size: 4096
    bias: 8000
  - type: depth_of_field
    coc: 0.002
frames: 64
output:
  size: [960, 540]
  path: airports.png
