name: fixed
tau: 5
drop: 0.0
seed: 0
continuous: false  # true: tau is a real-valued delay in frames (0.5 = 100 ms; with data.timing phases the ages are real)
