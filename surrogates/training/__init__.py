"""Training orchestration: ``fit.train(cfg)`` (what ``train.py`` calls), the callbacks
(provenance, preemption), warm starts and the rank-zero logger."""
