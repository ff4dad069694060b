"""One optimal-control problem at a time: the five ``chase solve`` problems from a dict or JSON.
"""
