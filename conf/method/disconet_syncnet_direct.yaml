# @package _global_
# DiscoNet + SyncNet's estimation and time modulation around direct's one-pass estimator.
defaults:
  - override /fuser: disconet
  - override /compensator: syncnet_direct
