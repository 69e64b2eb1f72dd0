"""wakeplan surrogates: data, networks, models, training, checkpoints, inference.

Where things are: ``data/`` the dataset files, synthetic wakes, RANS builder and datamodule;
``networks/`` the ``torch.nn`` generators and discriminators of the paper (pure maths, no
training loop); ``cpu_kernels/`` the CPU inference engine; ``models/`` the LightningModules that
train them (``gan.SliceGAN``, ``gan.VolumeGAN``: optimisers, loss weighting, logging, generator
averaging), their losses and the registry of module classes; ``training/`` ``train(cfg)`` and its
callbacks; ``checkpoints/`` safe loading, export, model cards and ``inference.json``;
``inference/`` the slice-then-volume prediction evaluation uses. The modules at this level are
the shared utilities (atomic writes, config, metrics, mirror symmetry, names, hardware, CLI,
figures).
"""

from . import config as _config  # noqa: F401  (registers the ${run_id:} config resolver)
