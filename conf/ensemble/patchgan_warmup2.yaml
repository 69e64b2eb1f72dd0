# The 64^3 ensemble: `python evaluate.py +ensemble=patchgan_warmup2` adds the row
# patchgan_warmup2.expected_energy. Its members are two seeds (0 and 3) of model=patchgan_warmup at
# epoch 11 (checkpoints/patchgan_warmup); the row plans on sqrt(mean of the members' v^2) per voxel,
# which minimises the members' mean path energy (docs/evaluation.md). Two seeds of this recipe are
# steady where one is not: over epochs 3-11 every pair of five seeds stays within 0.4-1.6 points
# (standard deviation) of its mean, and the pairs' means differ by at most 3.5 points, while two of
# the five single runs end 6 points below the other three. The pair was chosen on the 55 validation
# conditions among the 10 pairs; held-out results and the per-epoch tables are in docs/findings.md.
patchgan_warmup2:
  ckpt:
    - ${paths.checkpoint_dir}/patchgan_warmup/seed0.ckpt
    - ${paths.checkpoint_dir}/patchgan_warmup/seed3.ckpt
  combine: [expected_energy]
