# Every directory in one place.
root_dir: .
data_dir: ${paths.root_dir}/data
checkpoint_dir: ${paths.root_dir}/checkpoints
# <time>_<host>-<pid>, or slurm-<job>[-<k>]: runs started together, or one after another in one job, never share one
output_dir: ${paths.root_dir}/outputs/${task_name}/${model.name}/${run_id:${paths.root_dir}/outputs/${task_name}/${model.name}}
