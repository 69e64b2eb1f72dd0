"""wakeplan surrogates: data, networks, losses, Lightning modules, checkpoints.

Where things are: ``networks/`` holds the ``torch.nn`` building blocks and the generators and
discriminators of the paper (pure maths, no training loop); ``modules.py`` holds the
LightningModules that train them (``SliceGAN``, ``VolumeGAN``: optimisers, loss weighting,
logging, generator averaging); ``losses.py`` the loss terms; ``data/`` the dataset files,
synthetic wakes and datamodule; ``checkpoints.py`` safe loading and export, ``registry.py`` the
table of module classes, ``callbacks.py`` provenance and preemption, ``pipeline.py`` the
slice-then-volume prediction used by evaluation.
"""

from . import config as _config  # noqa: F401  (registers the ${run_id:} config resolver)
