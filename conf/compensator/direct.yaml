# One-pass estimation (latcoop's own, not a paper method): a U-Net reads the k received maps, their
# differences, tau and the ego's map, and moves the newest map along tau x a learnt velocity, erases
# what a car left and adds a change; zero-initialised, so it starts equal to none.
name: direct
channels: ${encoder.channels}
history: ${data.history}
width: 64               # channels at full resolution; level l has width * (l + 2) / 2
levels: 3               # stride-2 levels below full resolution (3: the coarsest sees 1/8 of the map per cell)
max_tau: ${latency.max_tau} # latency (frames) that maps to 1.0 in the latency map T
max_flow: 2.0           # largest velocity, cells per frame (tanh bound; 2 cells of 2 m per 0.2 s = 20 m/s)
ego: true               # also read the ego's current map (where the ego sees the traffic now)
erase: true             # a learnt gate (1 at the start) clears the cells a car has left in the moved map
