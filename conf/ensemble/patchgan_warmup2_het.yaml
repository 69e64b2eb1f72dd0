# The 64^3 ensemble with heteroscedastic members: `python evaluate.py +ensemble=patchgan_warmup2_het`.
# The two warm-up seeds of patchgan_warmup2, each with the variance head trained on its own error
# (python train.py model=variance_head model.base=checkpoints/patchgan_warmup/seed{0,3}.ckpt,
# 4 epochs): four members, mu -+ sigma of each seed. Held out (55 synthetic conditions, 64^3):
# the same energy benefit as the two seeds alone (95.4 %), and a spread that ranks the regret
# (Spearman +0.40 [+0.16, +0.62] over conditions, against +0.19 without the heads;
# docs/findings.md, "Heteroscedastic members").
patchgan_warmup2_het:
  ckpt:
    - ${paths.checkpoint_dir}/patchgan_warmup/seed0.ckpt
    - ${paths.checkpoint_dir}/patchgan_warmup/seed3.ckpt
  variance_head:
    - ${paths.checkpoint_dir}/variance_head/patchgan_warmup_seed0.ckpt
    - ${paths.checkpoint_dir}/variance_head/patchgan_warmup_seed3.ckpt
  combine: [expected_energy]
