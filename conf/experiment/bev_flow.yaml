# @package _global_
# BEV flow's estimator on a trained DiscoNet (two-stage: encoder, fuser and head frozen): its
# velocity learns the tracks' future alone (model.motion_weight), no feature or detection loss, so
# a step costs the cached encoder features and the estimator only. 2000 steps of 8 under the
# paper's random latency (40 short epochs, each followed by a validation that logs the motion
# error; the lr steps down for the last 8): 23 minutes on 2 CPU cores beside other runs. Pass the DiscoNet:
#   latcoop fit experiment=bev_flow model.init_from=runs/.../disconet/checkpoints/last.ckpt
# Then experiment=bev_flow_e2e fine-tunes the fuser and head on the moved maps.
defaults:
  - override /data: default
  - override /method: disconet_bev_flow
  - override /model: two_stage
  - override /channel: exponential
data:
  batch_size: 8
model:
  motion_weight: 1.0
  detection_weight: 0.0
  feature_weight: 0.0
  fused_weight: 0.0
  attention_weight: 0.0
  estimate_weight: 0.0
  lr_milestones: [32]
trainer:
  max_epochs: 40
  limit_train_batches: 50
  limit_val_batches: 6
