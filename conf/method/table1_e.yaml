# @package _global_
# Table 1 row E: FASE, pyramid, no time modulation.
defaults:
  - override /fuser: disconet
  - override /compensator: fase
compensator:
  time_modulation: false
