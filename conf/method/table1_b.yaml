# @package _global_
# Table 1 row B: VE, pyramid, no time modulation.
defaults:
  - override /fuser: disconet
  - override /compensator: ve
compensator:
  time_modulation: false
