# Exact-planner trajectories (data for the path approximators, experiment=path_nn), cached next to the dataset.
_target_: surrogates.models.path_nn.PathDataModule
resolution: 64
path: ${paths.data_dir}/synthetic_${data.resolution}.h5
planner: ${model.planner}
extra_starts: 36             # random face starts per condition on top of the 36 seeded ones
batch_size: 256
seed: ${seed}
fractions: [0.8, 0.1, 0.1]
cache_dir: null
max_conditions: null
build_if_missing: true
