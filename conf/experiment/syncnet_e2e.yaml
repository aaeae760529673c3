# @package _global_
# The recipe that wins back 61-64 % of DiscoNet's AP@0.5 loss at tau = 5 (round ddp_long and
# make benchmark-e2e, docs/results/findings.md): SyncNet's estimation and time modulation around
# the one-pass U-Net (method=disconet_syncnet_direct), trained on a trained DiscoNet end to end (its encoder frozen,
# fuser and head fine-tuned at a tenth of the lr) towards the extrapolated target, 1200 steps of 8
# under the paper's random latency, on two CPU processes of 4 samples each. Pass the DiscoNet:
#   latcoop fit experiment=syncnet_e2e model.init_from=runs/.../disconet/checkpoints/last.ckpt
# On a machine with more cores or a GPU set trainer=default data.batch_size=8 (the same global batch);
# trainer.precision=bf16-mixed trained it 1.48x faster on this project's CPU, which has bfloat16
# instructions, and tested as float32's run did (docs/scaling.md).
defaults:
  - override /data: default
  - override /method: disconet_syncnet_direct
  - override /model: two_stage
  - override /channel: exponential
  - override /trainer: ddp_cpu
data:
  batch_size: 4           # per process: a global batch of 8
  supervision: extrapolated
model:
  freeze: [encoder]
  init_lr_scale: 0.1
  lr_milestones: [18]     # the lr steps down for the last quarter (step 900)
trainer:
  max_epochs: 24          # 24 short epochs of 50 batches, each followed by a validation (the learning curve)
  limit_train_batches: 50
  limit_val_batches: 6
