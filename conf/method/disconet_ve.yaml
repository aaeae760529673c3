# @package _global_
# DiscoNet + vanilla LSTM estimation (VE).
defaults:
  - override /fuser: disconet
  - override /compensator: ve
