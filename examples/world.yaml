# The world's 177 countries of Natural Earth's 1:110m map (public domain; the copy that pyogrio
# ships as a test fixture, see data/SOURCES.md), extruded by population (square-root scale) and
# coloured by continent. projection: auto takes Equal Earth for world-wide data and cuts the
# polygons drawn across ±180° (Fiji, Russia's Chukotka, Antarctica) at the map's seam.
scene:
  layers:
    - type: extrude
      path: data/naturalearth_lowres.shp
      projection: auto
      height:
        field: pop_est
        scale: sqrt
        range: [30000, 2500000]
        domain: [0, 1400000000]
      color:
        field: continent
        colormap: categorical
  ground:
    margin: 0.04
  light:
    direction: [-0.5, -0.8, 1.0]
    angular_radius: 2
  camera:
    fov: 30
    azimuth: -90
    elevation: 55
effects:
  - type: antialiasing
  - type: ssao
    radius: 400000
    bias: 10000
  - type: soft_shadows
    map_size: 4096
    bias: 20000
  - type: depth_of_field
    coc: 0.002
frames: 64
output:
  size: [960, 540]
  path: world.png
