# @package _global_
# Late fusion: every agent detects alone, boxes merged with NMS (newest received boxes).
defaults:
  - override /fuser: late
  - override /compensator: none
