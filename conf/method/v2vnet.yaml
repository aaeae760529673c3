# @package _global_
# V2VNet without latency compensation.
defaults:
  - override /fuser: v2vnet
  - override /compensator: none
