"""Checkpoint files and what travels with them: safe loading and export (``loading``; ``python -m
surrogates.checkpoints.loading``), the model card (``card``) and the inference settings beside a shipped
checkpoint (``run_settings``, its ``inference.json``)."""
