# @package _global_
# BEV flow end to end: from a checkpoint of experiment=bev_flow (DiscoNet + the trained estimator),
# the fuser and head fine-tuned on the moved maps under random latency beside the estimator (its
# motion loss kept), the encoder frozen; the loaded parts at a tenth of the lr. Its fair baseline is
# the same command with compensator=none (`experiment=finetune_e2e`), and its compensator's own
# share the same checkpoint tested with model.bypass_compensator=true. Pass the stage-1 run:
#   latcoop fit experiment=bev_flow_e2e model.init_from=runs/.../bev_flow/checkpoints/last.ckpt
defaults:
  - override /data: default
  - override /method: disconet_bev_flow
  - override /channel: exponential
data:
  batch_size: 8
model:
  freeze: [encoder]
  init_lr_scale: 0.1
  motion_weight: 1.0
  feature_weight: 0.0
  fused_weight: 0.0
  attention_weight: 0.0
  estimate_weight: 0.0
  lr_milestones: [9]
trainer:
  max_epochs: 12
  limit_train_batches: 50
  limit_val_batches: 6
