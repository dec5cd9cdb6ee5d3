"""Benchmarks of the corrector: core cost against the medianBlur floor, scaling, node latency
and throughput over DDS, offline bag correction and memory.

``python -m kinhand_ros.bench`` (``make bench``) runs every measurement in one run and prints
the table; ``--quick`` runs the same code at tiny sizes (the test suite's smoke run).
"""
