# DDP on the CPU with 2 spawned processes (gloo): checks distributed correctness without GPUs.
#   latcoop fit trainer=ddp_cpu data=tiny
defaults:
  - default
  - _self_
accelerator: cpu
devices: 2
num_nodes: 1
strategy: ddp_spawn_find_unused_parameters_true
sync_batchnorm: true
use_distributed_sampler: true
