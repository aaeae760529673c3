# CoBEVFlow: n = 10, p = 0.1 / 0.3 / 0.5 (mean 100 / 300 / 500 ms)
name: binomial
n: 10
p: 0.3
drop: 0.0
seed: 0
