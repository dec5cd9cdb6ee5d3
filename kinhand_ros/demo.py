"""``make demo``: the corrector on the built-in simulated scene, end to end over DDS.

Generates the built-in scene (the paper's protocol: one person walking toward a Kinect
0.8 m high from 4 m away, swinging both arms) if it is not cached yet, starts the corrector
node in its own process, replays the scene into it at the recorded 30 Hz, and prints the
paper's Tables 2 and 3 beside ours, and the path of the plot.
"""

import sys
import time

from kinhand_ros.evaluation.__main__ import DEFAULT_OUT, evaluate_bag, progress_bar
from kinhand_ros.sim.bag import fixture_bag

DEMO_SCENE = 'paper'


def main() -> int:
    """Run the demo; returns the exit code."""
    started = time.monotonic()
    print(f'demo 1/3: the built-in scene {DEMO_SCENE!r} (rendered once, then cached; about '
          'half a minute the first time)', flush=True)
    bag = fixture_bag(DEMO_SCENE, progress=progress_bar('rendering'))
    print(f'          {bag}', flush=True)
    print('demo 2/3: starting the corrector node and replaying the scene into it at 30 Hz',
          flush=True)
    figures, text = evaluate_bag(bag, DEFAULT_OUT / 'demo')
    print('demo 3/3: the report\n', flush=True)
    print(text)
    print(f'\nplot: {figures["files"]["plot"]}\njson: {figures["files"]["json"]}')
    print(f'demo done in {time.monotonic() - started:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
