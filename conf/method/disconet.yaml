# @package _global_
# DiscoNet without latency compensation.
defaults:
  - override /fuser: disconet
  - override /compensator: none
