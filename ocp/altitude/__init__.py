"""The altitude channel: chapter 4's laws, the (6.16) altitude OCP and the multi-target altitude of 6.4.2.
"""
