"""Chapter 5: the thesis' indices (5.30-5.36), the layers' counters, path errors and the tracking figure.
"""
