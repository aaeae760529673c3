# SyncNet's symbiotic estimation (F and W) and time modulation around direct's one-pass U-Net
# estimator (latcoop's, not a paper method): is the recurrent estimator what holds SyncNet back?
name: syncnet_direct
channels: ${encoder.channels}
history: ${data.history}
width: 64               # channels at full resolution; level l has width * (l + 2) / 2
levels: 3               # stride-2 levels below full resolution
max_tau: ${latency.max_tau} # latency (frames) that maps to 1.0 in the latency map T
max_flow: 2.0           # largest velocity, cells per frame (tanh bound)
ego: true               # also read the ego's current map
erase: true             # a learnt gate (1 at the start) clears the cells a car has left in the moved map
time_modulation: true   # blend F and W with the newest received ones by a learnt, latency-aware confidence
modulation_hidden: 16   # channels of the time-modulation CNNs m_F / m_W
confidence_bias: -2.0   # initial logit of the confidence M (-2: M = 0.12, trust the stale map first)
