# Heteroscedastic member: a head that predicts the per-voxel error variance of a frozen, shipped
# 3D generator (model.base), trained by Gaussian NLL on the wake region (surrogates/models/variance_head.py).
# python train.py model=variance_head model.base=checkpoints/patchgan/model.ckpt
_target_: surrogates.models.variance_head.VarianceHeadModule
name: variance_head
base: ${paths.checkpoint_dir}/patchgan/model.ckpt
resolution: ${data.resolution}
width: 16
dilations: [1, 2, 4, 1]      # at half resolution (stride): receptive field 34 voxels
stride: 2
lr: 1.0e-3
wake_radius_m: 10.0          # the wake region of the losses and the wake metrics
outside_weight: 0.1          # NLL weight outside the wake region (1 inside)
