# @package _global_
# DiscoNet + BEV flow (bev_flow: the objects of the newest received map moved along their estimated motion).
defaults:
  - override /fuser: disconet
  - override /compensator: bev_flow
