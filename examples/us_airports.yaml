# All 3 376 airports of vega_datasets' airports.csv (public domain data from ourairports.com;
# sign fixes in data/SOURCES.md) as Voronoi cells clipped to the United States of Natural
# Earth's 1:110m map (data/us-boundary.geojson, written by data/make_us_boundary.py), coloured
# by state: 56 categories, each its own colour of the default palette, listed in the legend.
scene:
  layers:
    - type: voronoi
      points:
        type: csv
        path: data/airports.csv
        x: longitude
        y: latitude
      projection: auto
      boundary:
        path: data/us-boundary.geojson
      gap: 8000
      height: 30000
      color:
        field: state
        colormap: categorical
  ground:
    margin: 0.02
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 2
  camera:
    fov: 20
    azimuth: -90
    elevation: 75
effects:
  - type: antialiasing
  - type: ssao
    radius: 60000
    bias: 2000
  - type: soft_shadows
    map_size: 4096
    bias: 4000
  - type: depth_of_field
    coc: 0.002
frames: 64
output:
  size: [960, 540]
  path: us_airports.png
  legend: right
