# @package _global_
# `make demo`, step 2: SyncNet trained on the frozen DiscoNet of step 1 (the two-stage recipe) under
# the paper's random latency (exponential, mean 5 frames). Pass model.init_from=<step 1 checkpoint>.
defaults:
  - override /data: default
  - override /method: disconet_syncnet
  - override /model: two_stage
  - override /channel: exponential
data:
  scenes: {train: 10, val: 1, test: 2}
  batch_size: 8
trainer:
  max_epochs: 1
  limit_train_batches: 40
  limit_val_batches: 2
test_after_fit: false
encoder:   # the coarse CPU encoder (fusion at 1/8, 4 m cells): as the step-1 checkpoint
  widths: [8, 16, 32]
  stride: 8
  convs_per_stage: 1
head:
  context: 0
hydra:
  run:
    dir: ${runs_dir}/demo/syncnet
