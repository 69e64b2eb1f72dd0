# The shipped PatchGAN GradNorm recipe with an adversarial warm-up: 3 epochs (330 batches of 4 at
# 64^3) on the content losses alone, the adversarial weight then rising linearly over 3 more, and
# the generator average starting with the adversarial term. Its held-out energy benefit stays
# within a few points of its run's mean from epoch 3 on (5 seeds measured), where the shipped
# recipe is still climbing until epoch 6; the seeds' means differ by up to 6 points, and after 12
# epochs a single run is below the shipped model. Two seeds of it, ensembled, are steady at every
# epoch from 3 on and above the shipped model: +ensemble=patchgan_warmup2 (docs/findings.md, "Two
# seeds of the warm-up PatchGAN").
defaults:
  - patchgan
  - _self_
name: patchgan_warmup
loss:
  adversarial_hold: 330
  adversarial_ramp: 330
ema_after_hold: true
