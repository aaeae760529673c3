# One SLURM job per sweep point (needs `pip install latcoop[slurm]`). Every job gets
# trainer.devices GPUs on each of trainer.num_nodes nodes, with one task per GPU: Lightning reads the
# ranks from SLURM, so trainer=ddp needs no extra launcher inside the job.
#   latcoop fit -m hydra/launcher=submitit_slurm trainer=ddp trainer.devices=4 \
#       hydra.launcher.partition=gpu compensator=none,ve,syncnet
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 1440
nodes: ${oc.select:trainer.num_nodes,1}
gpus_per_node: ${oc.select:trainer.devices,1}
tasks_per_node: ${oc.select:trainer.devices,1}
cpus_per_task: 8
mem_gb: null
name: latcoop-${task}
stderr_to_stdout: true
partition: null
qos: null
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
# SIGUSR1 this many seconds before the time limit; with max_num_timeout > 0 the job is requeued
# and resumes from its run folder (resume=<run folder>, docs/scaling.md).
signal_delay_s: 120
max_num_timeout: 0
additional_parameters: {}
array_parallelism: 64
setup: null
