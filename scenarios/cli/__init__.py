"""The ``chase`` command line: parses, prints and exits; the library never imports it.
"""
