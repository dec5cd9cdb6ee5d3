"""Benchmarks of the corrector: core cost against the medianBlur floor, scaling with bodies,
pixels, distance and depth size, node latency, loss and throughput over DDS (with the node's
own share against a pass-through node), offline bag correction and memory.

``python -m kinhand_ros.bench`` (``make bench``) runs every measurement in one run and prints
the tables; ``--quick`` runs the same code at tiny sizes (the test suite's smoke run).
"""
