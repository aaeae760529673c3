# Random batches with the right shapes and no learning signal: for wiring and speed checks.
name: random
grid:
  range: 32.0
  cell: 1.0
  z_cells: 4
history: 3
agents: 3
max_boxes: 4
batch_size: 2
samples: 8
num_workers: 0
seed: 0
