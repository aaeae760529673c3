# @package _global_
# Late fusion with a constant-velocity Kalman filter predicting neighbours' boxes to the present.
defaults:
  - override /fuser: late
  - override /compensator: kalman
