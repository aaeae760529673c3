# @package _global_
# Table 1 row D: FASE, single-scale, with time modulation.
defaults:
  - override /fuser: disconet
  - override /compensator: syncnet
compensator:
  scales: 1
