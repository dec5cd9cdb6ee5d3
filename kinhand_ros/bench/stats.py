"""Summaries of timing samples, process accounting from /proc, and the machine's description."""

import os
import platform
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

CLOCK_TICKS = os.sysconf('SC_CLK_TCK')


def summarize(samples_s: Sequence[float]) -> dict[str, float]:
    """Median, p99, mean and count of timing samples, in milliseconds.

    Args:
        samples_s: durations in seconds.

    Returns:
        ``{'median_ms', 'p99_ms', 'mean_ms', 'n'}``; NaN figures when there is no sample.
    """
    values = np.asarray(samples_s, dtype=np.float64) * 1e3
    if values.size == 0:
        return {'median_ms': float('nan'), 'p99_ms': float('nan'), 'mean_ms': float('nan'),
                'n': 0}
    return {'median_ms': float(np.median(values)), 'p99_ms': float(np.percentile(values, 99)),
            'mean_ms': float(values.mean()), 'n': int(values.size)}


def cpu_seconds(pid: int) -> float:
    """User plus system CPU time (seconds) the process ``pid`` has used so far."""
    text = Path(f'/proc/{pid}/stat').read_text()
    # The command name (field 2) may hold spaces; fields after its closing parenthesis are
    # plain: utime and stime are fields 14 and 15 of the whole line.
    fields = text[text.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def rss_bytes(pid: int) -> int:
    """The resident set size of process ``pid`` (VmRSS), bytes."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) * 1024
    raise RuntimeError(f'no VmRSS for process {pid}')


def _cpu_model() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def _memory_gib() -> float:
    try:
        for line in Path('/proc/meminfo').read_text().splitlines():
            if line.startswith('MemTotal:'):
                return int(line.split()[1]) / 2**20
    except OSError:
        pass
    return float('nan')


def machine() -> dict[str, str]:
    """The machine and the versions the figures were measured with."""
    import cv2

    try:
        load = ' '.join(f'{value:.2f}' for value in os.getloadavg())
    except OSError:
        load = 'unknown'
    return {'nproc': str(len(os.sched_getaffinity(0))), 'cpu': _cpu_model(),
            'ram_gib': f'{_memory_gib():.1f}', 'python': sys.version.split()[0],
            'numpy': np.__version__, 'opencv': cv2.__version__,
            'kernel': platform.release(), 'load_average': load}
