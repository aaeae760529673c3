# @package _global_
# `make demo`: DiscoNet on the default synthetic world, trained briefly without latency so that the
# whole demo (world generation included) takes minutes on 2 CPU cores (measured: README). Then the
# Makefile tests the checkpoint at tau = 0 and tau = 5 to show what latency does.
defaults:
  - override /data: default
  - override /method: disconet
  - override /channel: ideal
data:
  scenes: {train: 12, val: 2, test: 3}   # a subset of the default world's scenes (same cache)
  batch_size: 8
trainer:
  max_epochs: 1
  limit_val_batches: 10
test_after_fit: false
hydra:
  run:
    dir: ${runs_dir}/demo/fit
