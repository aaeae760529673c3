# DDP on the CPU with 2 spawned processes (gloo): checks distributed correctness without GPUs.
#   latcoop fit trainer=ddp_cpu data=tiny
defaults:
  - default
  - _self_
accelerator: cpu
devices: 2
num_nodes: 1
strategy: ddp_spawn_find_unused_parameters_true
# SyncBatchNorm needs GPUs (torch: "SyncBatchNorm layers only work with GPU modules"): each
# process normalises over its own batch here.
sync_batchnorm: false
use_distributed_sampler: true
