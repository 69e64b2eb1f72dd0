# The exact planners' trajectories over the RANS training conditions at 128^3 (the paper's path
# approximators on RANS): python train.py experiment=path_nn_rans model.planner=current (or cfd)
defaults:
  - trajectories
  - _self_
resolution: 128
path: ${paths.root_dir}/datasets/rans/rans_${data.resolution}.h5
split_file: ${paths.root_dir}/datasets/rans/split_${data.resolution}.json
build_if_missing: false
