# @package _global_
# V2VNet + SyncNet (feature branch only: V2VNet has no attention map).
defaults:
  - override /fuser: v2vnet
  - override /compensator: syncnet
