# The fresh test world of issue 46 (declared 2026-12-25 before the final measurement; no design
# choice was made on it): the default world's town, sensors and agents with other seeds and other
# traffic: denser (60 moving cars, 8 parked), a wider speed range (7-19 m/s) and more turning at
# junctions (turn_prob 0.5). Only its test split is used (`latcoop test ckpt_path=... data=fresh`);
# train and val hold one scene each so that a test does not generate 36 unused scenes.
defaults:
  - default
  - _self_
scenes: {train: 1, val: 1, test: 6}
seeds: {train: 100, val: 101, test: 102}
traffic:
  moving: 60
  parked: 8
  speed: [7.0, 19.0]
  turn_prob: 0.5
