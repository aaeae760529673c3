# V2X-Sim 2.0, preprocessed for detection by coperception's tools/det/create_data_det.py
# (see docs/datasets.md). Set the root on the command line or with $V2XSIM_ROOT:
#   latcoop fit experiment=paper_v2xsim data.root=/path/to/V2X-Sim-det
name: v2xsim
root: ${oc.env:V2XSIM_ROOT,null}   # holds <split_dir>/agent<a>/<scene>_<frame>/0.npy
grid:              # must be the grid the data was made with (the release: 256 x 256 x 13)
  range: 32.0      # half extent (m)
  cell: 0.25       # xy voxel (m)
  z_cells: 13      # 0.4 m z voxels
history: 3         # k received frames per neighbour
max_tau: 10        # samples support latencies up to this (t >= max_tau + k - 1)
batch_size: 4
num_workers: 4
cache_dir: null    # converted scenes go here; null: $LATCOOP_CACHE, else ~/.cache/latcoop
# The published 80 / 10 / 10 scene split (scene ids of V2X-Sim 2.0).
scenes:
  train: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 76, 77, 78, 79]
  val: [80, 81, 82, 83, 84, 85, 86, 87, 88, 89]
  test: [90, 91, 92, 93, 94, 95, 96, 97, 98, 99]
# Folder of each split under root (create_data_det.py --split).
split_dirs: {train: train, val: val, test: test}
agents: 6          # agent0 (the RSU) .. agent5; absent agents have placeholder files
rsu_agent: 0       # the static RSU: its LiDAR frame is each scene's world frame
# The release's anchors (w, l, angle) its box regression targets are relative to.
anchors:
  - [2.0, 4.0, 0.0]
  - [2.0, 4.0, 1.5707963267948966]
  - [2.0, 4.0, -0.7853981633974483]
  - [3.0, 12.0, 0.0]
  - [3.0, 12.0, 1.5707963267948966]
  - [3.0, 12.0, -0.7853981633974483]
boxes_mirrored: true   # the release stores boxes mirrored in x; undo it (docs/datasets.md)
own_car: false         # false: drop each agent's own car from its ground truth
shuffle_seed: 0
