# 3D autoencoder whose encoder is the Frechet distance's feature space (docs/evaluation.md).
_target_: surrogates.models.fid_encoder.FIDEncoderModule
name: fid_encoder
resolution: ${data.resolution}
width: 8
max_width: 64
num_features: 32
lr: 1.0e-3
