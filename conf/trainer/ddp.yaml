# Multi-GPU / multi-node DDP. Lightning detects the cluster environment itself (SLURM, torchrun,
# LSF, Kubeflow, ...); on one machine it starts one process per GPU by re-running the command line.
#   latcoop fit trainer=ddp trainer.devices=8                       (one node, 8 GPUs)
#   srun latcoop fit trainer=ddp trainer.devices=4 trainer.num_nodes=2   (SLURM: one task per GPU)
# Not inside a local multirun (-m): use trainer=ddp_spawn or hydra/launcher=submitit_slurm (docs/scaling.md).
defaults:
  - gpu
  - _self_
# The unused-parameter check keeps DDP correct when a step leaves a part without a gradient (e.g. a
# batch where every message was dropped never reaches the compensator); trainer.strategy=ddp is faster
# when every parameter always gets one.
strategy: ddp_find_unused_parameters_true
devices: auto
num_nodes: 1
# BatchNorm statistics over the global batch, so N GPUs x batch B trains like one GPU with N x B.
sync_batchnorm: true
# Lightning shards every loader across ranks (train: latcoop's per-epoch sampler is wrapped and sharded).
use_distributed_sampler: true
