"""The analysis layer: a study's numbers computed in memory, no file written.

:mod:`~deimos.study.analysis.load` reads a study's files into one long table; the paper's
aggregate, robust statistics, equal tracking, the training diagnostics and the claims'
verdicts are computed from it (:func:`~deimos.study.analysis.analyse.analyse`).
"""
