# @package _global_
# The paper's Fig. 6: SyncNet plugged into other fusers (V2VNet, the transformer fuser).
#   latcoop fit -m experiment=fig6
defaults:
  - override /callbacks: curriculum
hydra:
  sweeper:
    params:
      method: v2vnet,v2vnet_syncnet,attention,attention_syncnet
