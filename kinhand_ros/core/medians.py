"""Medians of small arrays without ``np.median``'s per-call overhead.

The core takes medians of a few dozen to a few hundred values many times per frame (hand
depths, learned offsets, forearm lengths); ``np.partition`` gives the same values several
times faster there.
"""

import numpy as np


def median(values: np.ndarray) -> float:
    """``np.median`` of a non-empty 1-D array (the mean of the two middle values if even)."""
    size = values.size
    middle = size // 2
    if size % 2:
        return float(np.partition(values, middle)[middle])
    low, high = np.partition(values, (middle - 1, middle))[middle - 1:middle + 1]
    return float((low + high) / 2.0)


def column_medians(values: np.ndarray) -> np.ndarray:
    """``np.median(values, axis=0)`` of a non-empty (n, k) array."""
    size = values.shape[0]
    middle = size // 2
    if size % 2:
        return np.partition(values, middle, axis=0)[middle].astype(np.float64)
    ordered = np.partition(values, (middle - 1, middle), axis=0)
    return (ordered[middle - 1] + ordered[middle]) / 2.0
