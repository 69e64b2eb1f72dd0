# @package _global_
# The RANS 2D3DGAN-SA at 128^3: python train.py experiment=rans_gan2d3d
# The paper's second architecture grown from the synthetic 64^3 2D3DGAN-SA (model=gan2d3d_sa_grown)
# and fine-tuned on the RANS training conditions (datasets/rans, its recorded split), its base
# trained too, with the PatchGAN recipe's 85 % of the GMSE weight on the wake's shear layer.
defaults:
  - override /data: rans
  - override /model: gan2d3d_sa_grown
task_name: rans
init_from: ${paths.checkpoint_dir}/gan2d3d_sa/model.ckpt
model:
  generator:
    train_base: true
  loss:
    shear_share: 0.85
trainer:
  max_epochs: 6
callbacks:
  model_checkpoint:
    save_top_k: -1   # every epoch's checkpoint: the epoch is chosen on the validation benefit
