# @package _global_
# Table 1 row F: FASE, pyramid, with time modulation (SyncNet).
defaults:
  - override /fuser: disconet
  - override /compensator: syncnet
