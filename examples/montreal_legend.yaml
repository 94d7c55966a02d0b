# montreal.yaml with its legend right of the map (output.legend: right): the winners' colours
# and the height scale of the votes cast. Montreal's 2013 mayoral election: 58 districts
# extruded by the votes cast (height) and coloured by the winning candidate (categorical:
# Coderre, Bergeron, Joly). Data: the Plotly package's sample data (plotly.data.election and
# election_geojson), see data/SOURCES.md.
# The CSV is joined on the district number: the GeoJSON feature id against district_id (the
# district names differ in one place: "112-De Lorimier" in the GeoJSON, "112-DeLorimier" in
# the CSV).
scene:
  layers:
    - type: extrude
      path: data/montreal-election-2013.geojson
      projection: transverse_mercator
      join:
        path: data/montreal-election-2013.csv
        column: district_id
        property: id
      height:
        field: total
        range: [0, 6000]
        domain: [0, 11050]
      color:
        field: winner
        colormap: categorical
  ground:
    margin: 0.08
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 2
  camera:
    fov: 30
    azimuth: -70
    elevation: 40
effects:
  - type: antialiasing
  - type: ssao
    radius: 1200
    bias: 20
  - type: soft_shadows
    map_size: 4096
    bias: 40
  - type: depth_of_field
    coc: 0.004
frames: 64
output:
  size: [960, 540]
  path: montreal_legend.png
  legend: right
