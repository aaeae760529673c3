# @package _global_
# DiscoNet + feature-attention symbiotic estimation (FASE, no time modulation).
defaults:
  - override /fuser: disconet
  - override /compensator: fase
