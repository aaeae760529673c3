# @package _global_
# DiscoNet + SyncNet (FASE + time modulation): the paper's method.
defaults:
  - override /fuser: disconet
  - override /compensator: syncnet
