# @package _global_
# DiscoNet + one-pass estimation (direct, latcoop's U-Net compensator).
defaults:
  - override /fuser: disconet
  - override /compensator: direct
