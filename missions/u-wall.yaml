# A search area cut by a no-fly wall (a power line corridor) with a gap at the west end:
# the free space is U-shaped, and home is south of the wall. Three vehicles, two sensors.
# Plan it with `uavcover plan missions/u-wall.yaml`; fly it with `uavcover fly ... --sim`.
name: u-wall-search
area:
  polygon: [[47.3700, 8.5400], [47.3700, 8.5490], [47.3758, 8.5490], [47.3758, 8.5400]]
no_fly:
  - polygon: [[47.3727, 8.5425], [47.3727, 8.5495], [47.3731, 8.5495], [47.3731, 8.5425]]
grid:
  cell_size_m: 20
  heading_deg: 0
altitude_m: 60
speed_m_s: 8
home: [47.3704, 8.5460]
team:
  - id: scout-1
    sensor: {hfov_deg: 84}   # 5 x 5 cells at 60 m
  - id: scout-2
    sensor: {hfov_deg: 84}
  - id: mapper-1
    sensor: {hfov_deg: 100}  # 7 x 7 cells
planners: [emac, frontier, nrl, lawnmower]
policy: builtin
max_steps: 600
