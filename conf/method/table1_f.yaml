# @package _global_
# Table 1 row F: FASE, pyramid, with time modulation: the paper's method itself (method=disconet_syncnet).
defaults:
  - disconet_syncnet
