name: uniform
low: 0
high: 10
drop: 0.0
seed: 0
