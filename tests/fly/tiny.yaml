# A small field for the flight tests: 10 x 8 cells of 20 m, two vehicles, 60 m footprints.
name: tiny-field
area:
  polygon: [[47.39780, 8.54560], [47.39780, 8.54820], [47.39920, 8.54820], [47.39920, 8.54560]]
grid:
  cell_size_m: 20
  heading_deg: 0
altitude_m: 20
speed_m_s: 12
home: [47.39775, 8.54565]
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
