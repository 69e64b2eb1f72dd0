"""The Lightning modules and what they train with: the GANs (``gan``: ``SliceGAN``,
``VolumeGAN``) and their options, losses, perceptual features and generator averaging; the FID
encoder, the path approximator and the variance head; ``registry``, the classes a checkpoint may
name. Nothing here loads a checkpoint (``surrogates.checkpoints.loading`` does)."""
