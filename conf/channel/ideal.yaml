name: ideal
drop: 0.0
seed: 0
