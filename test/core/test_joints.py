"""Tests of kinhand_ros.core.joints: the joints, the arms' chains and their sides."""

from kinhand_ros.core.joints import ARMS, Side


def test_each_side_s_other_is_the_opposite_one():
    assert Side.LEFT.other is Side.RIGHT and Side.RIGHT.other is Side.LEFT
    assert all(side.other.other is side for side in Side)


def test_each_arm_chain_is_on_its_own_side():
    assert all(chain.side is side for side, chain in ARMS.items())
