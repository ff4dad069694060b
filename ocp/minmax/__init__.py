"""Chapter 3's two-step pursuit-evasion game: the min-max tracker and the smart target's max-min evader.

The costs (thesis 3.12-3.23), the feasible-set boundaries (Fig. 3.3), the 2D-to-3D moving frame
(3.24-3.26) and both players' stage problems, solved by :mod:`chase.ocp.nlp`.
"""
