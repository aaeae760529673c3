# @package _global_
# The paper's Fig. 7 comparison: no collaboration, DiscoNet, late fusion + Kalman, DiscoNet + SyncNet.
#   latcoop fit -m experiment=fig7
# trains each (late_kalman reuses the single-agent detector design), then sweep each checkpoint over
# latency with `latcoop test ckpt_path=... -m channel=fixed channel.tau=0,1,2,3,4,5,6,7,8,9,10`.
# Compensators train under the paper's latency curriculum (callbacks=curriculum).
defaults:
  - override /callbacks: curriculum
hydra:
  sweeper:
    params:
      method: single,disconet,late_kalman,disconet_syncnet
trainer:
  # the curriculum (callbacks.latency_curriculum: tau 1..10, +1 every 3 epochs) takes 30 epochs;
  # 6 more train at random latency (exponential, mean 5), as the paper's schedule ends
  max_epochs: 36
