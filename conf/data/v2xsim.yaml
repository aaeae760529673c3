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
max_tau: ${latency.max_tau}  # samples support latencies up to this (t >= max_tau + k - 1)
frame_s: ${latency.frame_s}  # seconds between frames: the release's 5 Hz (the data module checks it)
batch_size: 4
num_workers: 4
cache_dir: null    # converted scenes go here; null: $LATCOOP_CACHE, else ~/.cache/latcoop
# Scene ids of each split (e.g. data.scenes.test=[5,8]); null: that split's list of the published
# 80 / 10 / 10 split, coperception's scene lists (shipped in latcoop/data/v2xsim/scene_split.json;
# val 1 3 4 63 65 68 76 78 79 84, test 5 8 19 27 28 29 91 92 96 97, train the other 80), which
# today's create_data_det.py uses to choose each scene's folder.
scenes: {train: null, val: null, test: null}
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
