# @package _global_
# The paper's Table 1 / Fig. 8 ablation: VE / FASE x single-scale / pyramid x time modulation.
#   latcoop fit -m experiment=table1
# then test each at tau = 1 and 5: latcoop test ckpt_path=... -m channel=fixed channel.tau=1,5
defaults:
  - override /callbacks: curriculum
hydra:
  sweeper:
    params:
      method: table1_a,table1_b,table1_c,table1_d,table1_e,table1_f
trainer:
  # the curriculum (callbacks.latency_curriculum: tau 1..10, +1 every 3 epochs) takes 30 epochs;
  # 6 more train at random latency (exponential, mean 5), as the paper's schedule ends
  max_epochs: 36
