"""The evaluation over real DDS: a replay into the node scores every frame; a wrong node fails."""

import pathlib

from kinhand_ros.evaluation.__main__ import evaluate_bag
from kinhand_ros.sim.bag import fixture_bag, read_truth

WRONG_NODE = pathlib.Path(__file__).resolve().parent / 'wrong_node.py'


def test_the_node_replayed_over_dds_gives_an_output_for_every_frame(tmp_path):
    bag = fixture_bag('paper_short')
    truth = read_truth(bag)
    figures, text = evaluate_bag(bag, tmp_path, speed=1.0)
    assert figures['frames_without_output']['samples'] == 0, text
    assert figures['n_samples'] == 2 * int(truth.reported.sum())
    assert (tmp_path / 'report.png').stat().st_size > 10_000
    assert (tmp_path / 'report.json').is_file()
    assert figures['latency']['p50_ms'] > 0
    # The correction is scored, and is far better than a wrong answer could be.
    assert figures['table3']['corrected']['all'] > 50.0, text


def test_a_deliberately_wrong_node_is_scored_as_wrong(tmp_path):
    bag = fixture_bag('paper_short')
    figures, text = evaluate_bag(bag, tmp_path, speed=2.0, node_module=str(WRONG_NODE))
    # Wrong answers, not missing ones, are what is scored here: most frames must have one
    # (at twice real time a loaded host may drop a few, which would score as misses anyway).
    assert figures['frames_without_output']['samples'] <= figures['n_samples'] // 10, text
    assert figures['table3']['corrected']['all'] == 0.0, text
    assert figures['table3']['raw']['all'] > 50.0, text
