# @package _global_
# `make demo`, step 2: BEV flow's estimator trained on the frozen DiscoNet of step 1 (experiment=bev_flow's
# recipe, shortened) under the paper's random latency. Pass model.init_from=<step 1 checkpoint>.
defaults:
  - override /data: default
  - override /method: disconet_bev_flow
  - override /model: two_stage
  - override /channel: exponential
data:
  scenes: {train: 10, val: 1, test: 2}
  batch_size: 8
model:
  motion_weight: 1.0
  detection_weight: 0.0
  feature_weight: 0.0
  fused_weight: 0.0
  attention_weight: 0.0
  estimate_weight: 0.0
trainer:
  max_epochs: 1
  limit_train_batches: 150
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
    dir: ${runs_dir}/demo/bev_flow
