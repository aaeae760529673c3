# The default world on the paper's grid: 0.25 m x 0.25 m x 0.4 m cells (256 x 256 x 13), as V2X-Sim in
# coperception. Same town, traffic, agents and LiDAR as default.yaml; ~8x more disk (bit-packed).
# Pair it with encoder=bev_unet_paper (in_channels follows data.grid.z_cells).
name: synthetic
grid:
  range: 32.0
  cell: 0.25
  z_cells: 13
  z_min: 0.2     # points below (ground returns) are dropped
  z_max: 5.4
history: 3       # k received frames per neighbour
max_tau: ${latency.max_tau}  # samples support latencies up to this (t >= max_tau + k - 1)
frame_s: ${latency.frame_s}  # seconds between frames: the world's (the data module checks it)
batch_size: 4
num_workers: 0
cache_dir: null  # null: $LATCOOP_CACHE, else ~/.cache/latcoop
gt_rule: visible # all | visible (>= 1 LiDAR point from any agent)
supervision: current  # compensator target: current (true grid at t) | motion (newest received grid re-rendered with the traffic of t) | extrapolated (... with the traffic its history predicts)
frames: 40       # 8 s at 5 Hz
scenes: {train: 32, val: 4, test: 6}
seeds: {train: 0, val: 1, test: 2}
shuffle_seed: 0
town:
  blocks: 4
  block_size: 18.0
  lane_width: 3.5
  parking_width: 2.5
  sidewalk: 1.5
  building_height: [8.0, 20.0]
  open_lot_prob: 0.0
traffic:
  moving: 48
  parked: 12
  speed: [9.0, 17.0]
  turn_speed: 9.0
  turn_prob: 0.3
  length: [3.8, 5.2]
  width: [1.7, 2.1]
  height: [1.4, 1.8]
  min_gap: 2.0
  headway: 0.8
  accel: 2.5
  brake: 5.0
  green_max: 6.0
  substeps: 2
agents:
  vehicles: 4
  rsu: true
  vehicle_sensor_height: 2.0
  rsu_height: 5.0
  radius: 40.0   # vehicles: random moving cars staying on average this near the RSU
timing:          # when each agent's LiDAR fires (docs/streaming.md, "Sensor phases")
  phase: synchronised  # synchronised | random | [one fraction in [0, 1) per agent]
  jitter: 0.0
lidar:
  channels: 32
  fov_up: 10.0
  fov_down: -30.0
  azimuth_step: 0.5
  max_range: 70.0
  range_noise: 0.02
