# The 128^3 ensemble: `python evaluate.py resolution=128 +ensemble=patchgan128` adds the row
# patchgan128.risk_q90. Its two members disagree where it matters: the 64^3 PatchGAN resized
# trilinearly, and the same model grown to 128^3 (checkpoints/patchgan_grown: a 128^3 head on the
# masked resize, 22 steps). The row plans on sqrt(q90 of the members' v^2) per voxel, so a voxel
# is as expensive as the member that finds it faster (docs/evaluation.md). Chosen on the 55
# validation conditions among six rows of two ensembles; held-out results in docs/findings.md,
# with its weakness: the grown member is one seed's draw, and a second seed's ensemble misses
# 88 % in two angle bins.
patchgan128:
  ckpt:
    - ${paths.checkpoint_dir}/patchgan/model.ckpt
    - ${paths.checkpoint_dir}/patchgan_grown/model.ckpt
  combine: [risk_q90]
