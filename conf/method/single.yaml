# @package _global_
# No collaboration (the lower bound).
defaults:
  - override /fuser: single
  - override /compensator: none
