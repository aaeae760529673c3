# @package _global_
# History-length ablation: DiscoNet + SyncNet with k = 2, 3, 4 received frames per neighbour.
#   latcoop fit -m experiment=history
defaults:
  - override /method: disconet_syncnet
  - override /callbacks: curriculum
hydra:
  sweeper:
    params:
      data.history: 2,3,4
trainer:
  # the curriculum (callbacks.latency_curriculum: tau 1..10, +1 every 3 epochs) takes 30 epochs;
  # 6 more train at random latency (exponential, mean 5), as the paper's schedule ends
  max_epochs: 36
