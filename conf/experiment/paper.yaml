# @package _global_
# The paper's settings: 128^3, lr 4e-5, batch 4 (PatchGAN GradNorm) or 2 (2D3DGAN-SA),
# lambda_MSE = lambda_GMSE = 200, 550 epochs. Meant for a GPU: add trainer=gpu or trainer=ddp.
data:
  resolution: 128
  batch_size: ${model.paper_batch_size}
model:
  optimizer_g: {lr: 4.0e-5}
  optimizer_d: {lr: 4.0e-5}
  loss:
    mse: 200.0
    gmse: 200.0
trainer:
  max_epochs: 550
