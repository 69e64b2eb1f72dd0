# The first RANS truth (the bare hull: no propeller, no prism layers, fresh water), kept to compare
# against and to reproduce the checkpoints trained on it (patchgan_grown_rans, slice2d_rans):
# python train.py experiment=rans_finetune data=rans_v1
defaults:
  - rans
  - _self_
path: ${paths.root_dir}/datasets/rans_v1/rans_${data.resolution}.h5
split_file: ${paths.root_dir}/datasets/rans_v1/split_${data.resolution}.json
