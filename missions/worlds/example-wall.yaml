# missions/example.yaml with a no-fly wall across the area (a power line), open only at
# the west end; home is south of it, so every return from the north must go round by the
# gap. Fly it through missions/worlds/example-world.geojson (docs/fly.md).
name: riverside-walled
area:                        # [lat, lon] pairs, around the boundary
  polygon: [[47.3769, 8.5417], [47.3790, 8.5470], [47.3745, 8.5502], [47.3731, 8.5440]]
no_fly:
  - polygon: [[47.3760, 8.5450], [47.3765, 8.5460], [47.3755, 8.5465]]
  - polygon: [[47.375907, 8.54305], [47.37766, 8.548392], [47.377595, 8.548438], [47.375843, 8.543096]]
grid:
  cell_size_m: 20
  heading_deg: auto          # align with the area's minimum rotated rectangle
altitude_m: 60               # above home
speed_m_s: 8
home: [47.3735, 8.5420]      # launch and recovery point; vehicles may override
team:
  - id: scout-1
    sensor: {hfov_deg: 84}   # 108 m footprint at 60 m: 5 x 5 cells
  - id: scout-2
    sensor: {hfov_deg: 84}
  - id: mapper-1
    sensor: {hfov_deg: 100}  # 143 m footprint: 7 x 7 cells
    launch: [47.3733, 8.5425]
planners: [emac, nrl, frontier, lawnmower]   # the first is flown; all are planned and logged
policy: builtin
max_steps: 400
factors:
  wind: {speed_m_s: 4, from_deg: 270, turbulence: 0.0}
  comm_delay_steps: 0
  dropout: {prob: 0.0, min_agents: 1}
