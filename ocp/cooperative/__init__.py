"""Chapter 6's decentralised cooperative tracker: the combined cost (6.14) and its Opti problem.
"""
