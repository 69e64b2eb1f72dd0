# SLURM through submitit (pip install -e '.[cluster]'):
#   python train.py -m hydra/launcher=slurm hydra.launcher.partition=gpu trainer=ddp trainer.devices=4 \
#       model=patchgan,gan2d3d_sa experiment=paper
#   python evaluate.py -m hydra/launcher=slurm eval.shard=0/4,1/4,2/4,3/4 eval.run_name=big   # then once without eval.shard
defaults:
  - submitit_slurm

timeout_min: 720
nodes: ${oc.select:trainer.num_nodes,1}   # the trainer's own node count
tasks_per_node: ${oc.select:trainer.devices,1}
gpus_per_node: ${oc.select:trainer.devices,1}
cpus_per_task: 8
mem_gb: 64
partition: null
