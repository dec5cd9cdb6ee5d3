"""The benchmark tables: figures against the issues' targets, as Markdown, and as JSON.

``rows`` is the main table (every figure, its target and whether it was met); ``range_rows``
is the grid of core time over the medianBlur floor by distance and depth size.
"""

import json
import math
from pathlib import Path

from kinhand_ros.bench.frames import FRAME_PERIOD_NS
from kinhand_ros.bench.report_node import Row, ms as _ms, node_rows, verdict as _verdict

# Issue 14's targets (issue 6's 6-bodies-over-one-body ratio is replaced by the budget of
# six bodies over the medianBlur floor; the absolute latency target by the node's share).
CORE_FLOOR_RATIO = 3.5
SIX_BODY_FLOOR_RATIO = 6.0
OFFLINE_OTHER_OVER_CORE = 1.0
# Issue 6's: "linear in the pixel count" (the time ratio may exceed the pixel ratio by this
# factor) and the offline rate.
LINEARITY_TOLERANCE = 1.25
OFFLINE_FPS = 300.0
FRAME_PERIOD_MS = FRAME_PERIOD_NS * 1e-6


def _core_rows(figures: dict) -> list[Row]:
    table = []
    core = figures.get('core')
    if core:
        table.append(('core per frame, 1 body, 512x424, paper scene (median / p99)',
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
    return table


def _body_rows(figures: dict) -> list[Row]:
    table = []
    bodies = figures.get('bodies') or {}
    for count, item in bodies.items():
        noun = 'body' if count == '1' else 'bodies'
        table.append((f'{count} {noun} walking at 2.9-4.6 m ({item["bodies"]:.1f} reported), '
                      'median / p99',
                      f'{_ms(item["core"]["median_ms"])} / {_ms(item["core"]["p99_ms"])}, '
                      f'{item["vs_one_body"]:.2f}x one body', '', ''))
    six = bodies.get('6') or {}
    if six:
        table.append(('6 bodies walking at 2.9-4.6 m / medianBlur', f'{six["ratio"]:.1f}x',
                      f'<= {SIX_BODY_FLOOR_RATIO:g}x',
                      _verdict(six['ratio'] <= SIX_BODY_FLOOR_RATIO)))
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
    return table


def _pixel_rows(figures: dict) -> list[Row]:
    table = []
    for size, item in (figures.get('pixels') or {}).items():
        ok = item['linearity'] <= LINEARITY_TOLERANCE if item['pixel_ratio'] > 1 else None
        blur = _ms(item['median_blur']['median_ms'])
        table.append((f'paper scene resized to {size}, median (medianBlur)',
                      f'{_ms(item["core"]["median_ms"])} ({blur}), {item["time_ratio"]:.2f}x '
                      f'time for {item["pixel_ratio"]:.2f}x pixels',
                      f'<= {LINEARITY_TOLERANCE:.2f} x pixel ratio' if ok is not None else '',
                      _verdict(ok)))
    return table


def _range_summary(figures: dict) -> list[Row]:
    ranges = figures.get('ranges') or {}
    singles = [(item['ratio'], f'{name} m, {size}') for size, scenes in ranges.items()
               for name, item in scenes.items() if name != 'mix6']
    table = []
    if singles:
        worst, where = max(singles)
        met = sum(ratio <= CORE_FLOOR_RATIO for ratio, _ in singles)
        table.append(('core / medianBlur, 1 standing body, every distance and size (worst)',
                      f'{worst:.1f}x at {where}; {met} of {len(singles)} cells within',
                      f'<= {CORE_FLOOR_RATIO}x', _verdict(met == len(singles))))
    for size, scenes in ranges.items():
        mix = scenes.get('mix6')
        if mix:
            table.append((f'6 bodies at 1.5-2.75 m, {size} ({mix["bodies"]:.1f} reported) / '
                          'medianBlur',
                          f'{mix["ratio"]:.1f}x ({_ms(mix["core"]["median_ms"])} / '
                          f'{_ms(mix["median_blur"]["median_ms"])})',
                          f'<= {SIX_BODY_FLOOR_RATIO:g}x',
                          _verdict(mix['ratio'] <= SIX_BODY_FLOOR_RATIO)))
    return table


def _offline_rows(figures: dict) -> list[Row]:
    offline = figures.get('offline')
    if not offline:
        return []
    if 'error' in offline:
        return [('offline bag correction', f'failed: {offline["error"][:80]}', '',
                 '**missed**')]
    other_over_core = offline['other_ms_per_frame'] / offline['core_ms_per_frame']
    return [('offline bag correction (output bag written)',
             f'{offline["fps"]:.0f} frames/s ({offline["frames"]} frames)',
             f'>= {OFFLINE_FPS:.0f} frames/s', _verdict(offline['fps'] >= OFFLINE_FPS)),
            ('offline: cost outside the core (read, decode, encode, write) / the core',
             f'{other_over_core:.2f} ({_ms(offline["other_ms_per_frame"])} / '
             f'{_ms(offline["core_ms_per_frame"])} per frame)',
             f'<= {OFFLINE_OTHER_OVER_CORE:g}',
             _verdict(other_over_core <= OFFLINE_OTHER_OVER_CORE)),
            ('offline bag correction (no output bag)',
             f'{offline["fps_no_write"]:.0f} frames/s', '', '')]


def rows(figures: dict) -> list[Row]:
    """(figure, value, target, verdict) rows of every figure that was measured."""
    return (_core_rows(figures) + _body_rows(figures) + _pixel_rows(figures)
            + _range_summary(figures) + node_rows(figures) + _offline_rows(figures))


def _cell(item: dict) -> str:
    verdict = 'met' if item['ratio'] <= CORE_FLOOR_RATIO else '**missed**'
    # The CPU-time ratio beside the wall-time one: on a shared host it is far less moved by
    # the other processes.
    return (f'{item["ratio"]:.1f}x {verdict} ({_ms(item["core"]["median_ms"])} / '
            f'{_ms(item["median_blur"]["median_ms"])}; CPU time {item["cpu_ratio"]:.1f}x; '
            f'hands from depth '
            f'{100 * item["hands_from_depth"]:.0f}%, {item["hand_pixels"]:.0f} px)')


def range_rows(figures: dict) -> list[list[str]]:
    """The grid: a header row of sizes, then one row per distance (``mix6``: six bodies)."""
    ranges = figures.get('ranges') or {}
    if not ranges:
        return []
    sizes = list(ranges)
    names = list(next(iter(ranges.values())))
    grid = [['distance'] + sizes]
    for name in names:
        label = '6 bodies, 1.5-2.75 m' if name == 'mix6' else f'{name} m'
        grid.append([label] + [_cell(ranges[size][name]) for size in sizes])
    return grid


def markdown(figures: dict) -> str:
    """The tables as Markdown, followed by the machine."""
    lines = ['| figure | value | target | |', '|---|---|---|---|']
    lines += [f'| {a} | {b} | {c} | {d} |' for a, b, c, d in rows(figures)]
    grid = range_rows(figures)
    if grid:
        lines += ['', 'Core per frame over one 5x5 medianBlur of the same frame (median core /'
                  f' median medianBlur; target <= {CORE_FLOOR_RATIO}x for one body, '
                  f'<= {SIX_BODY_FLOOR_RATIO:g}x for six):', '',
                  '| ' + ' | '.join(grid[0]) + ' |', '|' + '---|' * len(grid[0])]
        lines += ['| ' + ' | '.join(row) + ' |' for row in grid[1:]]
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
