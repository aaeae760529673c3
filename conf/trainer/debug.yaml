# One batch of train/val/test: checks that a configuration runs at all.
defaults:
  - default
  - _self_
accelerator: cpu
fast_dev_run: true
