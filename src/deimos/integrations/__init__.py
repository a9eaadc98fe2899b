"""Adapters that let the director choose the goals of other stacks' environments.

Each lives behind its own extra, so that ``import deimos.integrations`` needs only the core.
"""
