# @package _global_
# The paper's setting on V2X-Sim 2.0 (SyncNet, ECCV 2022, Sec. 4):
#   latcoop fit experiment=paper_v2xsim trainer=gpu data.root=/path/to/V2X-Sim-det
# 256 x 256 x 13 grid (0.25 x 0.25 x 0.4 m), coperception encoder widths, messages 256 -> 64
# channels (c = 2), k = 3, DiscoNet fusion + SyncNet, the latency curriculum (+1 frame every 10
# epochs up to 10, then exponential with mean 5); the paper trained on one GPU (trainer=gpu: the
# recipe names no hardware). The latency horizon (10 frames, as in the
# paper) is the root config's `latency` block: data, compensator, channel and curriculum follow it.
# Test at a fixed latency with
#   latcoop test ckpt_path=... channel=fixed channel.tau=5
# and at random latency with the exponential channel configured here.
defaults:
  - override /data: v2xsim
  - override /encoder: bev_unet_paper
  - override /compensator: syncnet
  - override /fuser: disconet
  - override /head: anchor
  - override /channel: exponential
  - override /callbacks: curriculum

data:
  grid: {range: 32.0, cell: 0.25, z_cells: 13}
  history: 3          # k
  batch_size: 4       # egos per batch (each with its 5 neighbour slots)
  num_workers: 8

encoder:
  widths: [32, 64, 128]   # 32@256^2, 64@128^2, 128@64^2
  channels: 256           # the collaboration layer, 256@32^2
  compression: 2          # c = 2: messages of 64 channels
  stride: 8

compensator:
  hidden: 64              # conv-LSTM width (the CPU preset uses 8)
  input_width: 0          # no input squeeze at the paper's size
  scales: 3               # pyramid levels (local-to-global)
  modulation_hidden: 32

head:
  context: 0              # the paper's decoder: no context blocks after fusion
  # The release's 6 anchors per cell as (length, width, yaw): its (w, l, angle) = (2, 4, 0),
  # (2, 4, pi/2), (2, 4, -pi/4), (3, 12, ...) turned clockwise, i.e. the same footprints.
  anchors:
    - [4.0, 2.0, 0.0]
    - [4.0, 2.0, 1.5707963267948966]
    - [4.0, 2.0, -0.7853981633974483]
    - [12.0, 3.0, 0.0]
    - [12.0, 3.0, 1.5707963267948966]
    - [12.0, 3.0, -0.7853981633974483]
  output_stride: 1          # anchors at every grid cell, as the paper
  score_threshold: 0.7      # the benchmark's evaluation threshold

# Validation / test latency: exponential, mean 5 frames, rounded, clipped to [0, latency.max_tau].
channel:
  mean: 5.0
  min_tau: 0

model:
  lr: 1.0e-3                # Adam, as the release
  weight_decay: 0.0
  lr_milestones: []
  # The paper ties the fused-feature and feature weights (one lambda_f); values follow the release
  # where it has them (0.5 * detection, 1.0 * fused) and 0.1 for the attention term it lacks.
  detection_weight: 0.5
  fused_weight: 1.0
  feature_weight: 1.0
  attention_weight: 0.1

trainer:                    # on top of the trainer you name (trainer=gpu: one GPU, 16-mixed precision)
  max_epochs: 120           # 100 curriculum epochs (tau 1..10, 10 epochs each) + 20 at random tau
  gradient_clip_val: 5.0
  log_every_n_steps: 50

callbacks:
  latency_curriculum:       # +1 frame every 10 epochs from 1 to 10, then exponential (mean 5)
    every_n_epochs: 10
