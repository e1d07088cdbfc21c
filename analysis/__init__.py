"""Exports, statistics, plots and reports of a study; reads the database or exported CSVs.

Imports ``study_protocol`` and ``models``, never ``app`` (docs/design.md section 2). One
concept per module:

- ``export`` — the tidy CSV folder of a database (``export_study``, ``export_zip``);
  ``codebook`` its columns, ``csv_cells`` how cells are written (formula cells
  neutralised), ``db`` / ``db_rows`` the read-only database side.
- ``tables`` — the tidy frames from a CSV folder or a database (``load``), parsed
  by ``parsing`` with messages naming file, line and column.
- ``measures`` — which trials count and the scores per participant and mapping.
- ``stats`` (options in ``config``, effect sizes in ``effect_sizes``),
  ``success``, ``learning`` — the tests and tables; ``study.analyse`` runs them all.
- ``figures_study``, ``report`` — the figures and the self-contained HTML report.
- ``synthetic`` — study data with known effects, written as an export folder.
- ``offline`` — the paper's offline model experiments.

Every error is an :class:`analysis.errors.AnalysisError`.
"""
