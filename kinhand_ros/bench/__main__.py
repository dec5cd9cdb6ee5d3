"""``python -m kinhand_ros.bench``: run every benchmark and print the table.

    python -m kinhand_ros.bench            # full sizes, a few minutes
    python -m kinhand_ros.bench --quick    # tiny sizes, the test suite's smoke run
    python -m kinhand_ros.bench --only core,pixels
"""

import argparse
import sys
from pathlib import Path
from typing import Optional, Sequence

from kinhand_ros.bench.report import markdown, write_json
from kinhand_ros.bench.run import QUICK, SECTIONS, Plan, run
from kinhand_ros.bench.transport import stay_private


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the benchmarks, print the Markdown table, write the JSON figures."""
    parser = argparse.ArgumentParser(prog='python -m kinhand_ros.bench',
                                     description='kinhand_ros benchmarks (issues 6 and 14)')
    parser.add_argument('--quick', action='store_true', help='tiny sizes, few frames')
    parser.add_argument('--only', default=','.join(SECTIONS),
                        help=f'comma-separated sections of {",".join(SECTIONS)}')
    parser.add_argument('--json', type=Path, default=Path('out/bench.json'),
                        help='where the figures are written (default out/bench.json)')
    args = parser.parse_args(argv)
    sections = tuple(name for name in args.only.split(',') if name)
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        parser.error(f'unknown sections: {", ".join(sorted(unknown))}')
    stay_private()  # the node runs: on this machine and a domain of their own
    figures = run(QUICK if args.quick else Plan(), sections)
    write_json(figures, args.json)
    print(markdown(figures))
    print(f'\nfigures written to {args.json} ({figures["elapsed_s"]:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
