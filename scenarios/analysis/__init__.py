"""What a closed-loop run produced: metrics, figures and output folders, generic and per chapter.
"""
