"""Chapter 6: team metrics (tracking fractions, altitude band, field of view, break-away) and figures 6.5-6.9.
"""
