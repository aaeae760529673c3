# @package _global_
# `make demo`, step 2: experiment=bev_flow's recipe (BEV flow's estimator on the frozen DiscoNet of
# step 1, random latency), shortened to 150 steps on the demo's scenes and coarse encoder. Pass
# model.init_from=<step 1 checkpoint>.
defaults:
  - bev_flow
  - _self_
data:
  scenes: {train: 10, val: 1, test: 2}
model:
  lr_milestones: []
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
