"""Chapters 3-4: manoeuvre load, approach, altitude band and image size metrics, their figures, Fig. 3.6's contours.
"""
