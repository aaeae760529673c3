# @package _global_
# Table 1 row A: VE, single-scale, with time modulation.
defaults:
  - override /fuser: disconet
  - override /compensator: ve
compensator:
  scales: 1
  time_modulation: true
