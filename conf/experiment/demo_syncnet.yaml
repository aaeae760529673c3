# @package _global_
# `make demo`, step 2: SyncNet trained on the frozen DiscoNet of step 1 (the two-stage recipe) under
# the paper's random latency (exponential, mean 5 frames). Pass model.init_from=<step 1 checkpoint>.
defaults:
  - override /data: default
  - override /method: disconet_syncnet
  - override /model: two_stage
  - override /channel: exponential
data:
  scenes: {train: 4, val: 1, test: 2}
  batch_size: 8
trainer:
  max_epochs: 1
  limit_train_batches: 20
  limit_val_batches: 2
test_after_fit: false
hydra:
  run:
    dir: ${runs_dir}/demo/syncnet
