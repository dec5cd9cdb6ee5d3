"""The default scenes render byte-identical frames across simulator changes.

The digests were taken from the simulator before the matrix models were added; a new model
must sit behind a config field whose default reproduces them. If a deliberate change to the
default scenes is made, re-take them with ``python test/sim/test_golden.py``.
"""

import hashlib
import sys

import numpy as np
import pytest

from kinhand_ros.sim import SCENES, generate

GOLDEN_FRAMES = 36
GOLDEN_WARMUP_S = 0.3
GOLDEN = {
    'paper': 'f88438d075d0eb7a',
    'out_of_plane': 'd147365c963de5b4',
    'two_bodies': '847d8399d38defef',
    'crossing': '43d746e2459a2bbe',
}


def scene_digest(name: str) -> str:
    """Return a hash of every frame's depth, body index, skeletons and truth."""
    config = SCENES[name].replace(n_frames=GOLDEN_FRAMES, warmup_s=GOLDEN_WARMUP_S)
    digest = hashlib.sha256()
    for sim in generate(config):
        frame = sim.frame
        digest.update(frame.depth.tobytes())
        digest.update(frame.body_index.tobytes())
        for skeleton in frame.skeletons:
            digest.update(np.int64(skeleton.body_id).tobytes())
            digest.update(np.asarray(skeleton.positions, np.float64).tobytes())
            digest.update(np.asarray(skeleton.states, np.uint8).tobytes())
        for body_id in sorted(sim.truth.bodies):
            body = sim.truth.bodies[body_id]
            digest.update(body.joints.tobytes())
            for side in sorted(body.hands, key=lambda side: side.value):
                digest.update(body.hands[side].visible_centre.tobytes())
    return digest.hexdigest()[:16]


@pytest.mark.parametrize('name', sorted(GOLDEN))
def test_default_scene_renders_as_before(name):
    assert scene_digest(name) == GOLDEN[name]


if __name__ == '__main__':
    for scene in GOLDEN:
        print(f'    {scene!r}: {scene_digest(scene)!r},')
    sys.exit(0)
