# @package _global_
# A tiny synthetic world for tests: 2 connected vehicles + 1 RSU, 64 x 64 x 4 grid, 4 scenes of
# 20 frames. Generates in a few seconds.
# It supports latencies up to 5 frames, not the root config's 10: it sets the root `latency` block
# (hence the global package), so channels, compensators and the curriculum follow under data=tiny.
latency:
  max_tau: 5
data:
  name: synthetic
  grid:
    range: 32.0
    cell: 1.0
    z_cells: 4
    z_min: 0.2
    z_max: 4.2
  history: 3
  max_tau: ${latency.max_tau}
  frame_s: ${latency.frame_s}
  batch_size: 4
  num_workers: 0
  cache_dir: null   # null: $LATCOOP_CACHE, else ~/.cache/latcoop
  gt_rule: visible  # all | visible (>= 1 LiDAR point from any agent)
  supervision: current  # compensator target: current (true grid at t) | motion (newest received grid re-rendered with the traffic of t) | extrapolated (... with the traffic its history predicts)
  frames: 20
  scenes: {train: 2, val: 1, test: 1}
  seeds: {train: 100, val: 101, test: 102}
  shuffle_seed: 0
  town:
    blocks: 2
    block_size: 30.0
    lane_width: 3.5
    parking_width: 2.5
    sidewalk: 1.5
    building_height: [8.0, 20.0]
    open_lot_prob: 0.0
  traffic:
    moving: 8
    parked: 8
    speed: [5.0, 15.0]
    turn_speed: 7.0
    turn_prob: 0.5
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
    vehicles: 2
    rsu: true
    vehicle_sensor_height: 2.0
    rsu_height: 5.0
    radius: 60.0
  timing:          # when each agent's LiDAR fires (docs/streaming.md, "Sensor phases")
    phase: synchronised  # synchronised | random | [one fraction in [0, 1) per agent]
    jitter: 0.0
  lidar:
    channels: 16
    fov_up: 10.0
    fov_down: -30.0
    azimuth_step: 1.0
    max_range: 50.0
    range_noise: 0.02
