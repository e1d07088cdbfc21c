"""Exports, statistics, plots and reports of a study; reads the database or exported CSVs.

Imports ``study_protocol`` and ``models``, never ``app`` (docs/design.md section 2). One
concept per module: ``export`` and ``codebook`` (the tidy CSVs), ``tables`` and ``parsing``
(the frames), ``measures``, ``stats``, ``success``, ``learning`` and ``study`` (the tests),
``figures_study`` and ``report``, ``synthetic`` and ``offline``. Every error is an
:class:`analysis.errors.AnalysisError`. The modules one by one: docs/design.md,
"analysis/__init__.py".
"""
