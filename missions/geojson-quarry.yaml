# Area and no-fly zone from GeoJSON files (lon, lat as the standard says); the area has a
# hole (a flooded pit nobody needs to see).
name: quarry-geojson
area:
  geojson: areas/quarry.geojson
no_fly:
  - geojson: areas/quarry-nofly.geojson
grid:
  cell_size_m: 15
  heading_deg: 10
altitude_m: 50
speed_m_s: 6
home: [53.7965, -1.5460]
team:
  - {id: alpha, sensor: {hfov_deg: 90}}
  - {id: bravo, sensor: {hfov_deg: 90}, launch: [53.7965, -1.5460]}
planners: [nrl]
max_steps: 400
