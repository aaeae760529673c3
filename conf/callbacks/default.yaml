# Named callbacks; set one to null to drop it (e.g. callbacks.early_stopping=null).
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${hydra:runtime.output_dir}/checkpoints
  filename: "best-{epoch:03d}"
  monitor: val/ap@0.5
  mode: max
  save_last: true
  save_top_k: 1
  auto_insert_metric_name: false
  every_n_train_steps: null   # also save last.ckpt every N steps (mid-epoch resume)
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
