"""Chapter 7: the mission's metrics (7.20), its files and its figures (Figs. 7.3-7.5, 7.8).
"""
