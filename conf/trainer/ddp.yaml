# Several GPUs or nodes: python train.py trainer=ddp trainer.devices=4 trainer.num_nodes=2
# (CPU processes for a check: trainer=ddp trainer.accelerator=cpu trainer.devices=2 trainer.precision=32-true)
defaults:
  - gpu
# A GAN step backpropagates through G with D's parameters frozen, and D's step leaves G's unused:
# DDP must be told, or it stops on the first batch ("parameters that were not used").
strategy: ddp_find_unused_parameters_true
devices: 4
num_nodes: 1
sync_batchnorm: false
use_distributed_sampler: true
