# The default callbacks plus the paper's latency curriculum: tau rises from `start` to `stop`,
# one step every `every_n_epochs`, then latencies are drawn from an exponential (mean then_mean,
# clipped to then_max). It drives the training data's channel only; validation and test use
# the configured channel.
defaults:
  - default
  - _self_
latency_curriculum:
  _target_: latcoop.latency.curriculum.LatencyCurriculum
  start: 1
  stop: ${latency.max_tau}       # up to the largest latency the samples support (the root latency block)
  every_n_epochs: 3
  then_mean: 5.0
  then_max: ${latency.max_tau}
