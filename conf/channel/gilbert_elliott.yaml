# Links with memory: a two-state Markov (Gilbert-Elliott) channel per link over the scene's frames,
# good and congested, each with its own exponential latency and drop probability. Bursts of
# congestion last 1 / p_bad_to_good frames on average; 25 % of the time is congested by default.
name: gilbert_elliott
p_good_to_bad: 0.1     # per frame
p_bad_to_good: 0.3     # per frame
good_mean: 1.0         # mean latency (frames) when good
bad_mean: 8.0          # ... when congested
good_drop: 0.0         # message loss probability when good
bad_drop: 0.2          # ... when congested
max_tau: ${latency.max_tau}
min_tau: 0
seed: 0
