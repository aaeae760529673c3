# @package _global_
# Late collaboration with the Kalman filter predicting along each box's heading (compensator.heading).
defaults:
  - override /fuser: late
  - override /compensator: kalman
compensator:
  heading: true
