# tiny.yaml with a no-fly wall across the field and a gap at the west end; home is south
# of the wall, so a return from the north must go around it (tests/fly/test_fly_world.py).
name: walled-field
area:
  polygon: [[47.39780, 8.54560], [47.39780, 8.54820], [47.39920, 8.54820], [47.39920, 8.54560]]
no_fly:
  - polygon: [[47.39843, 8.54620], [47.39843, 8.54830], [47.39857, 8.54830], [47.39857, 8.54620]]
grid:
  cell_size_m: 20
  heading_deg: 0
altitude_m: 20
speed_m_s: 12
home: [47.39775, 8.54700]
team:
  - id: a
    sensor: {footprint_m: 60}
  - id: b
    sensor: {footprint_m: 60}
planners: [lawnmower]
policy: builtin
max_steps: 200
factors:
  wind: {speed_m_s: 3, from_deg: 270, turbulence: 0.1}
