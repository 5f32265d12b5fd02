# A large search area (about 1.4 km x 1.1 km) at 10 m cells, six vehicles.
name: valley-search-large
area:
  polygon: [[46.5000, 7.9000], [46.5030, 7.9170], [46.4935, 7.9200], [46.4905, 7.9035]]
no_fly:
  - polygon: [[46.4975, 7.9084], [46.4978, 7.9090], [46.4975, 7.9096], [46.4972, 7.9090]]   # a power substation
  - polygon: [[46.4930, 7.9152], [46.4934, 7.9160], [46.4928, 7.9163]]   # a cable-car pylon
grid:
  cell_size_m: 10
  heading_deg: auto
altitude_m: 40
speed_m_s: 10
home: [46.4900, 7.9030]
team:
  - {id: uav-1, sensor: {hfov_deg: 84}}     # 72 m footprint: 7 x 7 cells
  - {id: uav-2, sensor: {hfov_deg: 84}}
  - {id: uav-3, sensor: {hfov_deg: 84}}
  - {id: uav-4, sensor: {hfov_deg: 100}}    # 95 m footprint: 9 x 9 cells
  - {id: uav-5, sensor: {hfov_deg: 100}}
  - {id: uav-6, sensor: {footprint_m: 90}}
planners: [nrl, lawnmower]
max_steps: 1500
factors:
  wind: {speed_m_s: 6, from_deg: 250, turbulence: 0.0}
