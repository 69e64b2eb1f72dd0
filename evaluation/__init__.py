"""wakeplan evaluation: every checkpoint scored on reconstruction and on planning benefit.

The pipeline of ``evaluate.py`` (``run.evaluate``), in order: ``selection`` (rows and
conditions) -> ``benchmark`` (plan and score each (condition, row) into a resumable cache;
rows come from ``sources``, records keep their paths, ``records``) -> ``aggregate`` (records by
row and bin, ``bins``) -> ``benefit`` (benefit recovered and its noise rules), ``tables``
(the paper's tables, rendered by ``table``), ``reconstruction_vs_utility`` and ``correlation``
(the sweep study), ``bootstrap`` (intervals) -> ``report`` (summary.md, figures from ``plots``
and ``examples``, ``timing``). ``reconstruction`` holds the field scores, ``conditions`` which
conditions each checkpoint saw, ``paper`` the source paper's numbers (the synthetic wakes'
calibration against them, and the epoch-stability study, are in ``studies/``).
"""
