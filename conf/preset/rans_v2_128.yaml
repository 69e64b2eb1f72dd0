# @package _global_
# The v2 RANS table at 128^3: python evaluate.py +preset=rans_v2_128
# The paper's two 3D architectures trained on the propelled, layered RANS truth (datasets/rans),
# each run as its inference.json says (its slice model, the slice model's planes set into the
# volume; no mirror planes: the swirl breaks both), and the path approximators trained on its
# exact routes, on the conditions none of them trained or validated on, beside current and cfd.
# The similarity rows: python -m studies.similarity_baseline (docs/rans.md). No Frechet distance:
# the RANS flow encoder was trained on the v1 truth.
dataset: ${paths.root_dir}/datasets/rans/rans_128.h5
resolution: 128
build_if_missing: false
ckpt:
  - ${paths.checkpoint_dir}/patchgan_grown_rans_v2/model.ckpt
  - ${paths.checkpoint_dir}/gan2d3d_sa_rans_v2/model.ckpt
fid_encoder: null
path_nn:
  current_nn: ${paths.checkpoint_dir}/current_nn_rans/model.ckpt
  cfd_nn: ${paths.checkpoint_dir}/cfd_nn_rans/model.ckpt
eval:
  run_name: rans_v2_128
  conditions: test
  compare_train: false
  paper_heuristic: false
  tie_break_samples: 3
