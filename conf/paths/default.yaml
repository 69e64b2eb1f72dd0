# Every directory in one place.
root_dir: .
data_dir: ${paths.root_dir}/data
checkpoint_dir: ${paths.root_dir}/checkpoints
# The folder Hydra makes for a training run (hydra.run.dir): <time>_<host>-<pid>, or
# slurm-<job>[-<k>]: runs started together, or one after another in one job, never share one
run_dir: ${paths.root_dir}/outputs/${task_name}/${model.name}/${run_id:${paths.root_dir}/outputs/${task_name}/${model.name}}
# Where this run writes: Hydra's own folder for it (run_dir, or a multirun job's folder, the one
# Lightning hands to DDP ranks). Scripts that compose without Hydra's runtime get run_dir
# (surrogates.config.compose_cfg).
output_dir: ${hydra:runtime.output_dir}
