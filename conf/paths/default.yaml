# Every directory in one place.
root_dir: .
data_dir: ${paths.root_dir}/data
checkpoint_dir: ${paths.root_dir}/checkpoints
output_dir: ${paths.root_dir}/outputs/${task_name}/${model.name}/${run_id:}   # <time>_<host>-<pid>, or slurm-<job>: runs started together never share one
