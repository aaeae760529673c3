# the paper: exponential with mean 5 frames, rounded, clipped to [min_tau, max_tau]
name: exponential
mean: 5.0
max_tau: ${latency.max_tau}   # the root latency block: the largest latency the samples support
min_tau: 0
drop: 0.0
seed: 0
continuous: false  # true: real-valued delays (no rounding; mean 0.5 = 100 ms), ages real with sensor phases (data.timing)
