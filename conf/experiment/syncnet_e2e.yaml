# @package _global_
# syncnet_direct end to end (SyncNet's estimation and time modulation around the one-pass U-Net,
# method=disconet_syncnet_direct): trained on a trained DiscoNet (its encoder frozen, fuser and head
# fine-tuned at a tenth of the lr) towards the extrapolated target, 1200 steps of 8 under the paper's
# random latency. Pass the DiscoNet:
#   latcoop fit experiment=syncnet_e2e model.init_from=runs/.../disconet/checkpoints/last.ckpt
# The recipe names no hardware: add trainer=gpu on a GPU. Its published rows (make benchmark-e2e,
# zoo:syncnet_e2e) trained on two CPU processes of 4 samples, the same global batch:
#   ... trainer=ddp_cpu data.batch_size=4
# trainer.precision=bf16-mixed trained it 1.48x faster on a CPU with bfloat16 instructions, and
# tested as float32's run did (docs/scaling.md).
defaults:
  - override /data: default
  - override /method: disconet_syncnet_direct
  - override /model: two_stage
  - override /channel: exponential
data:
  batch_size: 8
  supervision: extrapolated
model:
  freeze: [encoder]
  init_lr_scale: 0.1
  lr_milestones: [18]     # the lr steps down for the last quarter (step 900)
trainer:
  max_epochs: 24          # 24 short epochs of 50 batches, each followed by a validation (the learning curve)
  limit_train_batches: 50
  limit_val_batches: 6
