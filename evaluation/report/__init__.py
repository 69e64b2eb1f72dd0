"""Reporting: cached records by row and bin (``aggregate``, ``bins``), the benefit recovered and
its noise rules (``benefit``), intervals (``bootstrap``, ``headline``), the paper's tables
(``tables``, rendered by ``table``; the paper's figures in ``paper``), the sweep study
(``reconstruction_vs_utility``, ``correlation``), the ensembles' spread (``uncertainty``), and
the report folder itself (``summary``, ``figures``, ``examples``, ``timing``)."""
