"""Collision safety in one place: the chapter 5 safety layer (5.21-5.23), the team's QP safety filter
and the explicit corrections of 6.3.2.
"""
