"""Scoring: which rows and conditions (``selection``, ``sources``, ``ensembles``, ``conditions``),
then every (condition, row) planned and scored into a resumable cache (``benchmark``, ``cache``,
``records``, ``reconstruction``, ``workers``). Nothing here reads another record."""
