"""The general NLP layer: Opti problems built once, their backends, compiled forms and typed results.

Nothing here knows a thesis chapter; the problem families of :mod:`chase.ocp` are built on it.
"""
