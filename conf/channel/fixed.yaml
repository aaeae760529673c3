name: fixed
tau: 5
drop: 0.0
seed: 0
