"""``chase report``: every experiment as a job, written up as one HTML and markdown document.
"""
