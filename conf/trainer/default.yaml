# Arguments of lightning.Trainer (callbacks and loggers come from their own groups).
_target_: lightning.Trainer
accelerator: auto
devices: 1
max_epochs: 10
precision: 32-true
gradient_clip_val: 5.0
log_every_n_steps: 10
num_sanity_val_steps: 0
deterministic: ${deterministic}
fast_dev_run: false
limit_train_batches: 1.0
limit_val_batches: 1.0
limit_test_batches: 1.0
limit_predict_batches: 1.0
check_val_every_n_epoch: 1
