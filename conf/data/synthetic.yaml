# The default synthetic-wake dataset; built on first use when missing.
_target_: surrogates.data.datamodule.WakeDataModule
resolution: 64
path: ${paths.data_dir}/synthetic_${data.resolution}.h5
batch_size: 4
num_workers: auto     # 4 loader workers when a GPU is visible, else 0 (on a CPU they only steal cores)
pin_memory: null      # null: pinned when a GPU is visible
fractions: [0.8, 0.1, 0.1]
seed: ${seed}
holdout_speed: null   # e.g. [4.0, 5.0]: withhold these speeds (m/s) as the test split
holdout_angle: null   # e.g. [45, 50]
mirror: false         # port/starboard mirror augmentation (angle -> -angle)
build_if_missing: true
build_speeds: "0.1:5.0:0.1"  # quoted: YAML reads unquoted 1:4:1 as a base-60 number
build_angles: "0:50:5"
max_conditions: null
split_file: null      # a recorded split (JSON {train: [[U, theta], ...], val: [...], test: [...]} naming every condition
                      # of the file), e.g. datasets/rans/split_128.json; overrides fractions, seed and holdout_*
balance_headings: false   # true: repeat the training conditions of sparsely sampled headings (equal draws per heading)
bootstrap: null       # bagging: an integer seeds a bootstrap resample of the training conditions (an ensemble member)
