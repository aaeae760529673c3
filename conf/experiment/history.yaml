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
