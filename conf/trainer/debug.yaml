# One batch of train and validation (Lightning's fast_dev_run; the test after fit is skipped):
# checks that a configuration runs at all.
defaults:
  - default
  - _self_
accelerator: cpu
fast_dev_run: true
