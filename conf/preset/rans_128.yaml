# @package _global_
# The RANS headline table at 128^3: python evaluate.py +preset=rans_128
# The shipped RANS-trained model, run as its inference.json says (its slice model, the slice planes
# set into the volume, the mirror planes averaged in: chosen on the validation conditions), on the
# RANS conditions it never saw, beside current, cfd and nothing else; the Frechet distance in the
# RANS-trained feature space. Any key can still be overridden after the preset.
dataset: ${paths.root_dir}/datasets/rans_v1/rans_128.h5
resolution: 128
build_if_missing: false
ckpt:
  - ${paths.checkpoint_dir}/patchgan_grown_rans/model.ckpt
fid_encoder: ${paths.checkpoint_dir}/fid_encoder_rans/model.ckpt
path_nn:
  current_nn: null
  cfd_nn: null
eval:
  run_name: rans_128
  conditions: test
  compare_train: false
  paper_heuristic: false
  tie_break_samples: 3
