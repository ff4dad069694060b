"""Optimisation problems built once as CasADi Opti problems: a general NLP layer and the thesis' problem families."""
