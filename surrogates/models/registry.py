"""The LightningModule classes a checkpoint may name (``module_class``), and how errors call them.

Kept apart from the loader (``surrogates.checkpoints.loading``) so that no module class imports the code
that loads it.
"""

from __future__ import annotations

KIND_LABELS = {
    "SliceGAN": "slice model (python train.py model=slice2d)",
    "VolumeGAN": "3D generator (python train.py model=patchgan or model=gan2d3d_sa)",
    "FIDEncoderModule": "FID encoder (python train.py model=fid_encoder)",
    "PathNNModule": "path approximator (python train.py experiment=path_nn)",
    "VarianceHeadModule": "variance head of a 3D generator (python train.py model=variance_head)",
}


def module_classes() -> dict:
    """{class name: class} for every module a checkpoint may rebuild."""
    from .fid_encoder import FIDEncoderModule
    from .gan import SliceGAN, VolumeGAN
    from .path_nn import PathNNModule
    from .variance_head import VarianceHeadModule

    return {
        "SliceGAN": SliceGAN,
        "VolumeGAN": VolumeGAN,
        "FIDEncoderModule": FIDEncoderModule,
        "PathNNModule": PathNNModule,
        "VarianceHeadModule": VarianceHeadModule,
    }
