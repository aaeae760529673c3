# @package _global_
# `make demo`, step 1: DiscoNet on a subset of the default synthetic world, trained briefly without
# latency so that the whole demo (world generation included) takes a few minutes on 2 CPU cores
# (measured: README). It uses the coarse encoder (fusion at 1/8), which learns enough in one short
# epoch; the benchmark uses the default one. The demo then tests it at tau = 0 and 5, and the zoo's
# fully trained DiscoNet and bev_flow end to end beside it (python -m latcoop.cli.demo --print).
defaults:
  - override /data: default
  - override /method: disconet
  - override /channel: ideal
data:
  scenes: {train: 10, val: 1, test: 2}   # a subset of the default world's scenes (same cache)
  batch_size: 8
trainer:
  max_epochs: 1
  limit_val_batches: 4
test_after_fit: false
encoder:   # the coarse CPU encoder (fusion at 1/8, 4 m cells): ~3x faster to train than the default
  widths: [8, 16, 32]
  stride: 8
  convs_per_stage: 1
head:
  context: 0
hydra:
  run:
    dir: ${runs_dir}/demo/fit
