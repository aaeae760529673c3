# latcoop's root config. Swap any component on the command line, e.g.
#   latcoop fit compensator=syncnet fuser=disconet
# and sweep with Hydra multirun:  latcoop fit -m compensator=none,ve,syncnet
defaults:
  - _self_
  - data: default
  - channel: ideal
  # the error of the poses neighbours report with their messages (none | gaussian | drift)
  - pose_error: none
  - encoder: bev_unet
  - compensator: none
  - fuser: disconet
  - head: anchor
  - model: default
  - trainer: default
  - callbacks: default
  - logger: default
  # a named method (conf/method/): a fuser + compensator pairing from the paper's experiments
  - method: null
  - experiment: null
  - optional local: null

# Which job the CLI runs (set by `latcoop fit|validate|test|predict`).
task: fit
# Global seed (Python, numpy, torch, dataloader workers).
seed: 42
# Deterministic algorithms (slower; bit-for-bit repeatable runs on the same machine).
deterministic: false
# The latency model's two numbers, stated once: the data presets, the channels, the compensators
# and the latency curriculum interpolate them (`latency.max_tau=5` changes every one; data=tiny
# sets 5 itself). docs/world.md#the-latency-block.
latency:
  frame_s: 0.2   # seconds between frames (V2X-Sim's 5 Hz, which the synthetic world copies); the data module refuses another
  max_tau: 10    # the largest latency (frames) the samples support and the channels draw; the compensators' latency map reaches 1.0 here
# The AP protocol of validation and test (docs/metrics.md). Evaluating a checkpoint uses these, not
# the ones it was trained with: `latcoop test ckpt_path=... metric.sort=frame`. fit picks its best
# checkpoint by val/ap@0.5, so keep 0.5 in the list when training.
metric:
  iou_thresholds: [0.3, 0.5, 0.7]
  sort: global          # global: rank every detection of the split together; frame: OpenCOOD's per-frame order
  distance_bins: [0, 10, 20, 32]   # test AP by distance from the ego (m; bins 0-10, 10-20, 20-32, 32+), null: none
# A label for a variant of one component set (e.g. tag=nowarp): appended to the method name in
# results.json and reports, so `latcoop report` keeps the variants apart.
tag: null
# Show Lightning's own notices (devices, limits, checkpoint restores, its model summary and test
# table) and library deprecation warnings; false prints latcoop's lines and progress only.
verbose: false
# A checkpoint: fit resumes from it; validate/test/predict evaluate it and rebuild the model and data
# from the fit command line stored inside, followed by this one's overrides (what this one names
# changes, nothing else; docs/experiments.md). The channel and pose error are this command line's.
ckpt_path: null
# validate/test/predict refuse to run without ckpt_path; true evaluates an untrained model on purpose.
untrained: false
# After fit, evaluate the best checkpoint on the test split.
test_after_fit: true
stream_split: test  # the split latcoop stream plays: test, or val (to choose a design on)
# Where run folders go (env LATCOOP_RUNS overrides).
runs_dir: ${oc.env:LATCOOP_RUNS,runs}

hydra:
  run:
    dir: ${runs_dir}/${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${runs_dir}/multirun/${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [ckpt_path, task, hydra.run.dir, hydra.sweep.dir, runs_dir, trainer.fast_dev_run]
        kv_sep: "="
        item_sep: ","
