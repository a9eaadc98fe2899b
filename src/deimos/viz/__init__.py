"""Looking at what was trained: ``deimos play`` videos and ``deimos fear-map`` figures.

Nothing is imported here: :mod:`deimos.viz.play` must set ``MUJOCO_GL`` before MuJoCo loads.
"""
