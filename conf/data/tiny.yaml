# A tiny synthetic world for tests: 2 connected vehicles + 1 RSU, 64 x 64 x 4 grid, 4 scenes of
# 20 frames. Generates in a few seconds.
name: synthetic
grid:
  range: 32.0
  cell: 1.0
  z_cells: 4
  z_min: 0.2
  z_max: 4.2
history: 3
max_tau: 5
batch_size: 4
num_workers: 0
cache_dir: null   # null: $LATCOOP_CACHE, else ~/.cache/latcoop
gt_rule: visible  # all | visible (>= 1 LiDAR point from any agent)
frames: 20
scenes: {train: 2, val: 1, test: 1}
seeds: {train: 100, val: 101, test: 102}
shuffle_seed: 0
town:
  blocks: 2
  block_size: 30.0
traffic:
  moving: 8
  parked: 8
agents:
  vehicles: 2
  rsu: true
lidar:
  channels: 16
  azimuth_step: 1.0
  max_range: 50.0
