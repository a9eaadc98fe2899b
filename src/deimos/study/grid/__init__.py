"""The grid layer: a study's configuration, its runs (local or Ray), their status and collection.

Nothing here computes a result: :mod:`deimos.study.analysis` reads what these runs write.
"""
