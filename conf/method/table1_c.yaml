# @package _global_
# Table 1 row C: VE, pyramid, with time modulation.
defaults:
  - override /fuser: disconet
  - override /compensator: ve
compensator:
  time_modulation: true
