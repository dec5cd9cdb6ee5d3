"""The node's rows of the benchmark table: loss under each transport, the node's own share
of latency against the pass-through node, the rate ladder and memory."""

import math
from typing import Optional

Row = tuple[str, str, str, str]
# Issue 14: the node's end-to-end p99 against the pass-through's, in the same run.
SHARE_P99_RATIO = 1.5
# "RSS does not grow": growth from the first to the last checkpoint within this share.
RSS_GROWTH_PERCENT = 5.0
# What each transport is, as the table names it.
TRANSPORT_NAMES = {'default': 'default Fast DDS transport (512 KB shm segment)',
                   'large_shm': 'shipped profile params/fastdds_kinect.xml'}


def ms(value: Optional[float]) -> str:
    """A duration in milliseconds as the table prints it (None: JSON's NaN, none measured)."""
    return f'{value:.2f} ms' if value is not None and math.isfinite(value) else 'n/a'


def verdict(ok: Optional[bool]) -> str:
    """'met', '**missed**', or nothing when there is no target."""
    return '' if ok is None else ('met' if ok else '**missed**')


def _latency(run: dict) -> str:
    return (f'{ms(run["latency"]["median_ms"])} / {ms(run["latency"]["p99_ms"])}, '
            f'{run["lost"]} of {run["frames"]} frames lost')


def _transport_rows(transport: str, item: dict) -> list[Row]:
    name = TRANSPORT_NAMES.get(transport, transport)
    at_30 = item['latency']['at_30hz']
    # No target under the defaults: they show what an untuned deployment loses.
    shipped = transport == 'large_shm'
    table = [(f'node at 30 Hz, {name}, reliable publisher (p50 / p99, loss)',
              _latency(at_30), 'none lost' if shipped else '',
              verdict(at_30['lost'] == 0) if shipped else ''),
             (f'node CPU at 30 Hz, {name}', f'{100 * at_30["node_cpu"]:.0f}% of one core', '',
              '')]
    override = item.get('reliable_override')
    if override:
        run = override['at_30hz']
        applied = override['override_applied']
        value = _latency(run) + ('' if applied else
                                 ', OVERRIDE NOT APPLIED (subscriptions: ' + ', '.join(
                                     f'{t} {r}' for t, r in
                                     override['subscription_reliability'].items()) + ')')
        table.append((f'node at 30 Hz, {name}, reliable publisher, inputs overridden to '
                      'reliable (p50 / p99, loss)', value, 'none lost, override applied',
                      verdict(applied and run['lost'] == 0)))
    return table


def _share_rows(share: dict) -> list[Row]:
    table = []
    for distance, item in share.items():
        mine, floor = item['corrector'], item['passthrough']
        table.append((f'node share at 30 Hz, 1 body at {distance} m: corrector / pass-through '
                      'p50 / p99',
                      f'{ms(mine["latency"]["median_ms"])} / {ms(mine["latency"]["p99_ms"])} '
                      f'vs {ms(floor["latency"]["median_ms"])} / '
                      f'{ms(floor["latency"]["p99_ms"])} ({mine["lost"]} / {floor["lost"]} '
                      'lost)', '', ''))
        table.append((f'node share at {distance} m: p50 / p99 (corrector less pass-through), '
                      'p99 ratio',
                      f'{ms(item["share_p50_ms"])} / {ms(item["share_p99_ms"])}, '
                      f'{item["p99_ratio"]:.2f}x', f'p99 <= {SHARE_P99_RATIO}x pass-through',
                      verdict(item['p99_ratio'] <= SHARE_P99_RATIO)))
    return table


def _ladder_rows(name: str, latency: dict) -> list[Row]:
    if not latency.get('ladder'):
        return []
    best = latency.get('max_rate_run')
    tried = ', '.join(f'{run["rate_hz"]:.0f} Hz: {run["lost"]} lost' for run in latency['ladder'])
    value = (f'{latency["max_rate_hz"]:.0f} Hz, CPU {100 * best["node_cpu"]:.0f}%, '
             f'p99 {ms(best["latency"]["p99_ms"])} ({tried})' if best else f'none ({tried})')
    return [(f'node max rate without loss, {name}', value, '', '')]


def _memory_rows(memory: Optional[dict]) -> list[Row]:
    if not memory:
        return []
    rss = memory['rss_mib']
    first, last = str(memory['first']), str(memory['last'])
    ok = memory['growth_percent'] <= RSS_GROWTH_PERCENT and memory['lost'] == 0
    return [(f'node RSS after {first} / {last} frames',
             f'{rss[first]:.1f} / {rss[last]:.1f} MiB ({memory["growth_mib"]:+.1f} MiB, '
             f'{memory["growth_percent"]:+.1f}%), swing table {memory["table_entries"][first]}'
             f' / {memory["table_entries"][last]} entries, {memory["lost"]} lost',
             f'growth <= {RSS_GROWTH_PERCENT:.0f}%', verdict(ok))]


def node_rows(figures: dict) -> list[Row]:
    """The rows of every node figure measured (``figures['node']``)."""
    table = []
    for transport, item in (figures.get('node') or {}).items():
        if 'error' in item:
            table.append((f'node ({transport} transport)', f'failed: {item["error"][:80]}',
                          '', '**missed**'))
            continue
        table += _transport_rows(transport, item)
        table += _share_rows(item.get('share') or {})
        table += _ladder_rows(TRANSPORT_NAMES.get(transport, transport), item['latency'])
        table += _memory_rows(item.get('memory'))
    return table
