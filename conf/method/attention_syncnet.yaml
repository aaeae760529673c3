# @package _global_
# Transformer fuser + SyncNet (feature branch only).
defaults:
  - override /fuser: attention
  - override /compensator: syncnet
