"""Do no harm on real depth: UTD-MHAD subject 1 (part of it), offline through the core.

Real Kinect depth with the real SDK skeleton (see ``../shared/data/utd_mhad/README.md``),
made into a live-like stream with INFERRED hands and wrists by
``kinhand_ros.evaluation.real_depth``. Per arm, the corrector must not make any joint worse
than the tracker gave it: TRACKED and INFERRED hands at least as often within the paper's
2 cm of the reference hand, INFERRED wrists no farther from the SDK wrist on average, TRACKED
wrists never moved, and no hand sample without output. The floors keep the figures this
session measured from sliding back. Skips with a message where the data is absent.
Run ``python test/test_accuracy_real_depth.py`` to print the figures.
"""

import os
import pathlib
import sys

import pytest

from kinhand_ros.evaluation import real_depth
from kinhand_ros.evaluation.real_depth import source

DATA_DIR = pathlib.Path(os.environ.get('KINHAND_REAL_DEPTH', real_depth.DEFAULT_DIR))
SUBJECT = 1
# One-arm and two-arm actions, hands in front of the torso (clap, arm cross, boxing, push).
ACTIONS = (2, 4, 6, 9, 13, 18)
ARMS = ('left', 'right')
# Corrected hands within 2 cm (%) this part of subject 1 must keep (measured: see README).
FLOORS = {('left', 'tracked'): 60.0, ('right', 'tracked'): 60.0,
          ('left', 'inferred'): 15.0, ('right', 'inferred'): 30.0}

needs_data = pytest.mark.skipif(
    not source.subject_file(DATA_DIR, SUBJECT).is_file(),
    reason=f'UTD-MHAD subject {SUBJECT} is not in {DATA_DIR} (set KINHAND_REAL_DEPTH to '
           'the folder holding utd_mhad_s1.npz to run this test)')


def evaluate(out: pathlib.Path) -> dict:
    """The figures of the corrector on the test's part of subject 1, offline."""
    result, _ = real_depth.evaluate_subjects(DATA_DIR, [SUBJECT], out, offline=True,
                                             actions=ACTIONS, plot=False)
    return result


@pytest.fixture(scope='module')
def figures(tmp_path_factory) -> dict:
    return evaluate(tmp_path_factory.mktemp('real_depth_accuracy'))


@needs_data
@pytest.mark.parametrize('arm', ARMS)
@pytest.mark.parametrize('state', ('tracked', 'inferred'))
def test_hands_are_not_made_worse_than_the_tracker(figures, arm, state):
    hands = figures['by_arm'][arm]['hands']
    assert hands['raw'][f'n_{state}'] > 0, 'no such hand sample in the stream'
    assert hands['corrected'][state] >= hands['raw'][state]
    assert hands['corrected'][state] >= FLOORS[(arm, state)]


@needs_data
@pytest.mark.parametrize('arm', ARMS)
def test_inferred_wrists_are_no_worse_than_the_trackers_guess(figures, arm):
    wrists = figures['by_arm'][arm]['wrists']['inferred']
    assert wrists['raw']['n'] > 0
    assert wrists['corrected']['missing'] == 0
    assert wrists['corrected']['mean'] <= wrists['raw']['mean']


@needs_data
@pytest.mark.parametrize('arm', ARMS)
def test_tracked_wrists_are_never_moved(figures, arm):
    wrists = figures['by_arm'][arm]['wrists']['tracked']
    assert wrists['raw']['n'] > 0
    assert wrists['corrected']['max'] == 0.0


@needs_data
def test_every_hand_sample_has_an_output(figures):
    assert figures['hands']['corrected']['missing'] == 0
    assert figures['without_output']['hand'] == 0


if __name__ == '__main__':
    import tempfile
    if not source.subject_file(DATA_DIR, SUBJECT).is_file():
        sys.exit(f'UTD-MHAD subject {SUBJECT} is not in {DATA_DIR}')
    with tempfile.TemporaryDirectory() as folder:
        found = evaluate(pathlib.Path(folder))
    for arm in ARMS:
        hands, wrists = found['by_arm'][arm]['hands'], found['by_arm'][arm]['wrists']
        print(f"{arm:6} hands TRACKED {hands['raw']['tracked']:5.1f} -> "
              f"{hands['corrected']['tracked']:5.1f}  INFERRED {hands['raw']['inferred']:5.1f} -> "
              f"{hands['corrected']['inferred']:5.1f}  INFERRED wrist mean "
              f"{1000 * wrists['inferred']['raw']['mean']:.0f} -> "
              f"{1000 * wrists['inferred']['corrected']['mean']:.0f} mm")
