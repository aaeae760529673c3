# @package _global_
# Early fusion: neighbours' raw grids merged before encoding (the upper bound; stale under latency).
defaults:
  - override /fuser: early
  - override /compensator: none
