"""The benchmark table: figures against the issue's targets, as Markdown, and as JSON."""

import json
import math
from pathlib import Path
from typing import Optional

from kinhand_ros.bench.frames import FRAME_PERIOD_NS

# The targets of issue 6.
CORE_FLOOR_RATIO = 3.5
SIX_BODY_RATIO = 2.5
# "Linear in the pixel count": the time ratio may exceed the pixel ratio by this factor.
LINEARITY_TOLERANCE = 1.25
LATENCY_P99_MS = 10.0
OFFLINE_FPS = 300.0
# "RSS does not grow": growth from the first to the last checkpoint within this share.
RSS_GROWTH_PERCENT = 5.0
FRAME_PERIOD_MS = FRAME_PERIOD_NS * 1e-6


def _ms(value: float) -> str:
    return f'{value:.2f} ms' if math.isfinite(value) else 'n/a'


def _verdict(ok: Optional[bool]) -> str:
    return '' if ok is None else ('met' if ok else '**missed**')


def rows(figures: dict) -> list[tuple[str, str, str, str]]:
    """(figure, value, target, verdict) rows of every figure that was measured."""
    table = []
    core = figures.get('core')
    if core:
        table.append(('core per frame, 1 body, 512x424 (median / p99)',
                      f'{_ms(core["core"]["median_ms"])} / {_ms(core["core"]["p99_ms"])}',
                      '', ''))
        table.append(('5x5 medianBlur of the same frame (median)',
                      _ms(core['median_blur']['median_ms']), '', ''))
        table.append(('core / medianBlur', f'{core["ratio"]:.1f}x',
                      f'<= {CORE_FLOOR_RATIO}x', _verdict(core['ratio'] <= CORE_FLOOR_RATIO)))
        table.append(('core / medianBlur, CPU time', f'{core["cpu_ratio"]:.1f}x', '', ''))
        steps = core['steps_ms']
        table.append(('core steps (median): region / split / arms',
                      ' / '.join(_ms(steps[name]) for name in ('region', 'split', 'arms')),
                      '', ''))
    paced = figures.get('core_paced')
    if paced:
        control = paced['control']
        table.append(('core per frame after 1/30 s idle, as at 30 Hz (median / p99)',
                      f'{_ms(paced["core"]["median_ms"])} / {_ms(paced["core"]["p99_ms"])}, '
                      f'medianBlur {_ms(paced["median_blur"]["median_ms"])} '
                      f'({paced["ratio"]:.1f}x)', '', ''))
        table.append(('the machine waking: one tiny numpy call after 1/30 s idle vs warm',
                      f'{control["after_idle_us"]:.0f} us vs {control["warm_us"]:.1f} us', '',
                      ''))
    bodies = figures.get('bodies') or {}
    for count, item in bodies.items():
        target, verdict = '', ''
        if count == '6':
            target = f'<= {SIX_BODY_RATIO}x'
            verdict = _verdict(item['vs_one_body'] <= SIX_BODY_RATIO)
        noun = 'body' if count == '1' else 'bodies'
        table.append((f'{count} {noun} ({item["bodies"]:.1f} reported), median / p99',
                      f'{_ms(item["core"]["median_ms"])} / {_ms(item["core"]["p99_ms"])}, '
                      f'{item["vs_one_body"]:.2f}x one body', target, verdict))
    six = bodies.get('6') or {}
    if 'per_extra_body_ms' in six:
        table.append(('6 bodies: per extra body / per-frame part',
                      f'{_ms(six["per_extra_body_ms"])} / {_ms(six["frame_part_ms"])}', '', ''))
        table.append(('6 bodies: share of the 30 Hz frame period',
                      f'{100.0 * six["core"]["median_ms"] / FRAME_PERIOD_MS:.0f}%', '', ''))
    paced_bodies = figures.get('bodies_paced') or {}
    if paced_bodies:
        value = ' / '.join(_ms(item['core']['median_ms']) for item in paced_bodies.values())
        if '6' in paced_bodies:
            value += f', 6 = {paced_bodies["6"]["vs_one_body"]:.2f}x one body'
        table.append((f'{" / ".join(paced_bodies)} bodies after 1/30 s idle (median)', value,
                      '', ''))
    pixels = figures.get('pixels') or {}
    for size, item in pixels.items():
        ok = item['linearity'] <= LINEARITY_TOLERANCE if item['pixel_ratio'] > 1 else None
        blur = _ms(item['median_blur']['median_ms'])
        table.append((f'{size} depth, median (medianBlur)',
                      f'{_ms(item["core"]["median_ms"])} ({blur}), {item["time_ratio"]:.2f}x '
                      f'time for {item["pixel_ratio"]:.2f}x pixels',
                      f'<= {LINEARITY_TOLERANCE:.2f} x pixel ratio' if ok is not None else '',
                      _verdict(ok)))
    for transport, item in (figures.get('node') or {}).items():
        if 'error' in item:
            table.append((f'node ({transport} transport)', f'failed: {item["error"][:80]}',
                          '', '**missed**'))
            continue
        latency = item['latency']
        at_30 = latency['at_30hz']
        ok = at_30['latency']['p99_ms'] <= LATENCY_P99_MS and at_30['lost'] == 0
        table.append((f'node end-to-end at 30 Hz, {transport} transport (p50 / p99)',
                      f'{_ms(at_30["latency"]["median_ms"])} / {_ms(at_30["latency"]["p99_ms"])},'
                      f' {at_30["lost"]} of {at_30["frames"]} frames lost',
                      f'p99 <= {LATENCY_P99_MS:.0f} ms, none lost', _verdict(ok)))
        table.append((f'node CPU at 30 Hz, {transport} transport',
                      f'{100 * at_30["node_cpu"]:.0f}% of one core', '', ''))
        best = latency.get('max_rate_run')
        if latency.get('ladder'):
            tried = ', '.join(f'{run["rate_hz"]:.0f} Hz: {run["lost"]} lost'
                              for run in latency['ladder'])
            value = (f'{latency["max_rate_hz"]:.0f} Hz, CPU {100 * best["node_cpu"]:.0f}%, '
                     f'p99 {_ms(best["latency"]["p99_ms"])} ({tried})' if best else
                     f'none ({tried})')
            table.append((f'node max rate without loss, {transport} transport', value, '', ''))
        memory = item.get('memory')
        if memory:
            rss = memory['rss_mib']
            first, last = str(memory['first']), str(memory['last'])
            ok = memory['growth_percent'] <= RSS_GROWTH_PERCENT and memory['lost'] == 0
            table.append((f'node RSS after {first} / {last} frames',
                          f'{rss[first]:.1f} / {rss[last]:.1f} MiB '
                          f'({memory["growth_mib"]:+.1f} MiB, {memory["growth_percent"]:+.1f}%), '
                          f'swing table {memory["table_entries"][first]} / '
                          f'{memory["table_entries"][last]} entries, {memory["lost"]} lost',
                          f'growth <= {RSS_GROWTH_PERCENT:.0f}%', _verdict(ok)))
    offline = figures.get('offline')
    if offline:
        if 'error' in offline:
            table.append(('offline bag correction', f'failed: {offline["error"][:80]}', '',
                          '**missed**'))
        else:
            table.append(('offline bag correction (output bag written)',
                          f'{offline["fps"]:.0f} frames/s ({offline["frames"]} frames; core '
                          f'{offline["core_ms_per_frame"]:.2f} ms + other '
                          f'{offline["other_ms_per_frame"]:.2f} ms per frame)',
                          f'>= {OFFLINE_FPS:.0f} frames/s',
                          _verdict(offline['fps'] >= OFFLINE_FPS)))
            table.append(('offline bag correction (no output bag)',
                          f'{offline["fps_no_write"]:.0f} frames/s', '', ''))
    return table


def markdown(figures: dict) -> str:
    """The table as Markdown, preceded by the machine."""
    lines = ['| figure | value | target | |', '|---|---|---|---|']
    lines += [f'| {a} | {b} | {c} | {d} |' for a, b, c, d in rows(figures)]
    machine = figures.get('machine') or {}
    if machine:
        lines += ['', 'Machine: ' + ', '.join(f'{key} {value}' for key, value in machine.items())]
    return '\n'.join(lines)


def write_json(figures: dict, path: Path) -> None:
    """Write the figures as JSON (NaN written as null)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_clean(figures), indent=2) + '\n')


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(key): _clean(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(item) for item in value]
    return value
