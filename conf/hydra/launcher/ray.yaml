# Sweep points as Ray tasks, on this machine or an existing Ray cluster (needs `pip install latcoop[ray]`).
#   latcoop fit -m hydra/launcher=ray hydra.launcher.ray.init.address=auto compensator=none,ve,syncnet
# Ray reserves remote.num_gpus GPUs per sweep point and sets CUDA_VISIBLE_DEVICES for it.
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null   # null: start Ray locally; "auto" or "ray://host:10001": join a cluster
  remote:
    num_gpus: 1
    num_cpus: 4
    max_calls: 1    # a fresh worker process per sweep point (no CUDA state carried over)
