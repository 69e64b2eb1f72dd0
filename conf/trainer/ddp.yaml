# Several GPUs or nodes: python train.py trainer=ddp trainer.devices=4 trainer.num_nodes=2
defaults:
  - gpu
strategy: ddp
devices: 4
num_nodes: 1
sync_batchnorm: false
use_distributed_sampler: true
