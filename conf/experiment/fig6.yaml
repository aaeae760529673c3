# @package _global_
# The paper's Fig. 6: SyncNet plugged into other fusers (V2VNet, the transformer fuser).
#   latcoop fit -m experiment=fig6
defaults:
  - override /callbacks: curriculum
hydra:
  sweeper:
    params:
      method: v2vnet,v2vnet_syncnet,attention,attention_syncnet
trainer:
  # the curriculum (callbacks.latency_curriculum: tau 1..10, +1 every 3 epochs) takes 30 epochs;
  # 6 more train at random latency (exponential, mean 5), as the paper's schedule ends
  max_epochs: 36
