# @package _global_
# Transformer (per-pixel multi-head attention) fuser without latency compensation.
defaults:
  - override /fuser: attention
  - override /compensator: none
