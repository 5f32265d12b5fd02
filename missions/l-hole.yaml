# An L-shaped survey area (a valley and its side arm) with a no-fly hole (a school) in the
# arm and a second no-fly zone that leaves a narrow passage at the corner. Two vehicles.
# Plan it with `uavcover plan missions/l-hole.yaml`.
name: l-valley-survey
area:
  polygon:
    - [47.3700, 8.5400]
    - [47.3700, 8.5480]
    - [47.3725, 8.5480]
    - [47.3725, 8.5432]
    - [47.3762, 8.5432]
    - [47.3762, 8.5400]
no_fly:
  - polygon: [[47.3738, 8.5410], [47.3738, 8.5422], [47.3746, 8.5422], [47.3746, 8.5410]]
  - polygon: [[47.3712, 8.5427], [47.3712, 8.5440], [47.3725, 8.5440], [47.3725, 8.5427]]
grid:
  cell_size_m: 20
  heading_deg: 0
altitude_m: 50
speed_m_s: 8
home: [47.3703, 8.5470]
team:
  - id: quad-1
    sensor: {hfov_deg: 90}
  - id: quad-2
    sensor: {hfov_deg: 90}
planners: [emac, frontier, nrl, lawnmower]
policy: builtin
max_steps: 600
