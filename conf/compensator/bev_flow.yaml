# Objects moved, not features regressed (latcoop's, after CoBEVFlow's BEV flow): a U-Net reads the
# k received maps, their differences, tau and the ego's map and estimates each cell's velocity where
# the content is; the newest map is splatted forward along tau x velocity, vacated cells cleared.
# Train its velocity on the tracks' future with model.motion_weight (experiment=bev_flow).
name: bev_flow
channels: ${encoder.channels}
history: ${data.history}
width: 32               # estimator channels at full resolution; level l has width * (l + 2) / 2
levels: 2               # stride-2 levels below full resolution
max_tau: ${latency.max_tau} # latency (frames) that maps to 1.0 in the latency map T
max_flow: 2.0           # largest velocity, feature cells per frame (tanh bound; 2 cells of 2 m per 0.2 s = 20 m/s)
ego: true               # also read the ego's current map
moving_weight: 20.0     # splatting weight of a cell that moves >= 1 cell (a static one: 1)
source: feature         # who estimates the velocity: feature (the receiver, from the received maps) | grid (each sender, from its own grids; 2 more channels per message)
z_cells: ${data.grid.z_cells}   # source=grid: the grid's height cells
stride: ${encoder.stride}       # source=grid: the collaboration layer's stride
