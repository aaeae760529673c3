# @package _global_
# The fair baseline of experiment=bev_flow_e2e: the same fine-tuning of a trained DiscoNet (encoder
# frozen, fuser and head at a tenth of the lr, random latency, the same steps and detection loss)
# with no compensator. Pass the DiscoNet:
#   latcoop fit experiment=finetune_e2e model.init_from=runs/.../disconet/checkpoints/last.ckpt
defaults:
  - override /data: default
  - override /method: disconet
  - override /channel: exponential
data:
  batch_size: 8
model:
  freeze: [encoder]
  init_lr_scale: 0.1
  lr_milestones: [9]
trainer:
  max_epochs: 12
  limit_train_batches: 50
  limit_val_batches: 6
