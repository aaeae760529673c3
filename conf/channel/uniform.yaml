name: uniform
low: 0
high: ${latency.max_tau}   # up to the largest latency the samples support (the root latency block)
drop: 0.0
seed: 0
