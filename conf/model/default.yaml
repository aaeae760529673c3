# CollaborativeDetector arguments (the four components are built from their own groups).
lr: 1.0e-3
weight_decay: 0.0
# Step the learning rate down by lr_gamma at these epochs (empty: constant).
lr_milestones: []
lr_gamma: 0.1
range_m: ${data.grid.range}
# Loss weights (paper Sec. 3.4): detection, fused-feature, neighbour feature, attention.
detection_weight: 1.0
fused_weight: 1.0
feature_weight: 1.0
attention_weight: 0.1
# How the compensator's feature estimate is scored against the true current feature: mse (plain),
# or motion (squared error weighted 1 on cells of moving cars and static_weight elsewhere, divided by
# the stale message's: 1 = as good as none, 0 = perfect). estimate_weight: the same loss on the
# estimate before time modulation, so the estimator learns while the confidence M is low.
feature_loss: motion
static_weight: 0.5
estimate_weight: 1.0
# A warping compensator's flow trained on the world's own motion (latcoop.model.flow_loss; synthetic data,
# which knows where every car was): mean flow error in cells on moved cells + static_weight x static.
flow_weight: 0.0
# A forward-moving compensator's displacement (bev_flow) trained on the tracks' future
# (latcoop.data.motion.forward_motion, what annotated tracks give): mean error in feature cells on
# the cells a car covers + static_weight x elsewhere.
motion_weight: 0.0
# ... and its weight on the cells no car covers (target 0): small, because a car covers 2-3 feature
# cells of 2 m whose edges mix car and road, and a large weight there shrinks the cars' estimated
# motion (0.5: the estimate's median length was a third of the true one on validation).
motion_static_weight: 0.05
# Received grids of a frozen (two-stage) or evaluating encoder are encoded once and looked up by
# agent-frame after that (latcoop.model.feature_cache): at most this many GiB per split; 0 = off.
feature_cache_gib: 4.0
# Two-stage recipe: load weights from a trained detector (non-strict) and freeze these parts.
init_from: null
freeze: []
# The learning rate of the parts loaded by init_from is lr x this (the parts not frozen: for example
# model.freeze=[encoder] fine-tunes fuser and head beside a fresh compensator, end to end as the paper
# trains); 1 = the same lr as the fresh parts.
init_lr_scale: 1.0
# Knowledge distillation (DiscoNet): an early-fusion checkpoint as a frozen teacher; its encoder
# feature of the latency-free merged scene supervises the fused map (weight distill_weight).
teacher: null
distill_weight: 1.0
# Evaluation only: the same checkpoint with its compensator bypassed (the newest received message
# goes to the fuser, or late fusion, as it is; every other weight unchanged), so that
# `latcoop test ckpt_path=... model.bypass_compensator=true` beside the plain test measures what the
# compensator itself adds. fit refuses it; a model without a compensator has nothing to bypass.
bypass_compensator: false
