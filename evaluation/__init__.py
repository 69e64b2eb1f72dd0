"""wakeplan evaluation: every checkpoint scored on reconstruction and on planning benefit.

``evaluate.py`` runs ``run.evaluate``: ``score/`` plans and scores each (condition, row) into a
resumable cache (rows from ``score.sources``, conditions from ``score.selection``), and
``report/`` turns the cached records into tables, intervals, figures and ``summary.md``. The
two meet only through the cache's records (``score.benchmark.load_records``). Studies that use
them (the synthetic wakes' calibration, epoch stability) are in ``studies/``.
"""
