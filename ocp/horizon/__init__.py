"""Chapter 7's horizon tracking problem (7.8-7.10) and the NMPC that solves it with Opti.
"""
