"""NodeConfig, the declared settings and params/corrector.yaml."""

import dataclasses

import pytest
import yaml

from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.types import Intrinsics
from kinhand_ros.node_config import NodeConfig, all_settings, is_read_only, render_params_yaml
from node_harness import PARAMS_FILE


def test_defaults_are_valid_and_kinect_v2():
    config = NodeConfig()
    assert config.validate() is None
    assert config.default_intrinsics() == Intrinsics.kinect_v2()
    assert (config.sync_tolerance_ns, config.sync_max_wait_ns) == (0, 200_000_000)


@pytest.mark.parametrize('changes, words', [
    ({'sync_tolerance_s': 0.5}, 'sync_tolerance_s must be <= 0.05'),
    ({'primary_body': 'tallest'}, 'primary_body must be one of'),
    ({'publish_markers': 1}, 'publish_markers must be a bool'),
    ({'sync_buffer_frames': 1.5}, 'sync_buffer_frames must be an integer'),
    ({'marker_alpha': float('nan')}, 'marker_alpha must be finite'),
])
def test_invalid_values_name_the_field_and_the_reason(changes, words):
    assert words in NodeConfig().replace(**changes).validate()


def test_topic_like_settings_are_read_only():
    assert is_read_only('state_file') and is_read_only('input_queue_depth')
    assert not is_read_only('primary_body') and not is_read_only('median_kernel')


def test_every_setting_has_a_description_and_numbers_have_a_range():
    for _, item in all_settings():
        assert item.metadata['description'], item.name
        if isinstance(item.default, (int, float)) and not isinstance(item.default, bool):
            assert item.metadata['low'] is not None and item.metadata['high'] is not None, \
                item.name


def test_core_and_node_settings_never_share_a_name():
    core = {item.name for item in dataclasses.fields(CorrectorConfig)}
    node = {item.name for item in dataclasses.fields(NodeConfig)}
    assert not core & node


def test_the_yaml_lists_exactly_the_declared_parameters_with_their_defaults():
    """Regenerate with ``python -m kinhand_ros.node_config`` when a setting changes."""
    document = yaml.safe_load(PARAMS_FILE.read_text())
    values = document['corrector']['ros__parameters']
    declared = {item.name: item.default for _, item in all_settings()}
    assert list(values) == list(declared)
    for name, default in declared.items():
        assert values[name] == default and type(values[name]) is type(default), name
    lines = PARAMS_FILE.read_text().splitlines()
    for index, line in enumerate(lines):
        if line.startswith('    ') and not line.strip().startswith('#'):
            assert lines[index - 1].strip().startswith('#'), f'no comment above {line!r}'
    assert PARAMS_FILE.read_text() == render_params_yaml()
