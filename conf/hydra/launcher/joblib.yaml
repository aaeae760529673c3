# Local parallel sweep: each sweep point runs in its own worker process (needs `pip install latcoop[joblib]`).
#   latcoop fit -m hydra/launcher=joblib hydra.launcher.n_jobs=4 compensator=none,ve,syncnet
# Each run is a whole training: keep n_jobs x (threads per run) within the machine's cores, and use
# trainer=ddp_spawn (not ddp) if each point itself trains on several GPUs.
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 2
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
