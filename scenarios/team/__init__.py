"""Chapter 6 coordination: the team layer, its table, the target cluster and break-away task assignment.
"""
