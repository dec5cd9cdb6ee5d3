"""Scoring the corrector against the simulator's ground truth, beside the paper's figures.

``metrics`` holds the pure-numpy criteria and tables, ``outputs`` pairs collected outputs
with a scene's truth, ``report`` prints the tables, writes the JSON and saves the plot.
"""
