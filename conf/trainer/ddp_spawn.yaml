# DDP with spawned worker processes: does not re-run the command line, so it works inside a local
# multirun (-m, e.g. with hydra/launcher=joblib), notebooks and tests. Slower start than trainer=ddp
# (the model and data are pickled to each worker), single node only.
defaults:
  - ddp
  - _self_
strategy: ddp_spawn_find_unused_parameters_true
num_nodes: 1
