"""Parameters over real DDS: the YAML file, List/Describe/Get/SetParameters from another node."""

import dataclasses
import math

import numpy as np
import pytest
import rclpy
import yaml
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (DescribeParameters, GetParameters, ListParameters,
                                SetParameters, SetParametersAtomically)

from kinhand_msgs.msg import CorrectionStatus
from kinhand_ros.core.config import CorrectorConfig
from kinhand_ros.core.joints import ARMS
from kinhand_ros.node_config import all_settings
from node_harness import (PARAMS_FILE, Client, NodeProcess, assert_points_match,
                          expected_outputs, frames_of, replay, sim_messages, stamp_ns)

SEGMENT = 6
PARAMETER_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
                   float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def value_of(message: ParameterValue):
    return {ParameterType.PARAMETER_BOOL: message.bool_value,
            ParameterType.PARAMETER_INTEGER: message.integer_value,
            ParameterType.PARAMETER_DOUBLE: message.double_value,
            ParameterType.PARAMETER_STRING: message.string_value}.get(message.type)


def parameter(name: str, value) -> Parameter:
    message = ParameterValue()
    if isinstance(value, bool):
        message.type, message.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        message.type, message.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        message.type, message.double_value = ParameterType.PARAMETER_DOUBLE, value
    else:
        message.type, message.string_value = ParameterType.PARAMETER_STRING, value
    return Parameter(name=name, value=message)


@pytest.fixture(scope='module')
def stream():
    return sim_messages(3 * SEGMENT, lateral_offsets_m=(0.0, 0.9), seed=3)


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    """The node started from a YAML whose primary-body policy differs from the default."""
    folder = tmp_path_factory.mktemp('params')
    document = yaml.safe_load(PARAMS_FILE.read_text())
    document['corrector']['ros__parameters'].update(primary_body='largest_id',
                                                    marker_alpha=0.5)
    params_file = folder / 'corrector.yaml'
    params_file.write_text(yaml.safe_dump(document))
    rclpy.init()
    node = NodeProcess(folder / 'node.log', '-p', 'sync_max_wait_s:=3.0',
                       params_file=params_file)
    client = Client('params_client', node)
    try:
        assert client.wait_for_discovery(), f'no discovery:\n{node.output()}'
        yield client, node
    finally:
        client.destroy()
        node.kill()
        rclpy.try_shutdown()


def get(client: Client, names: list[str]) -> list:
    response = client.call(GetParameters, 'corrector/get_parameters',
                           GetParameters.Request(names=names))
    assert response is not None, 'GetParameters did not answer'
    return [value_of(value) for value in response.values]


def set_parameters(client: Client, *parameters: Parameter):
    response = client.call(SetParameters, 'corrector/set_parameters',
                           SetParameters.Request(parameters=list(parameters)))
    assert response is not None, 'SetParameters did not answer'
    return response.results


def test_list_parameters_shows_every_setting(session):
    client, _ = session
    response = client.call(ListParameters, 'corrector/list_parameters',
                           ListParameters.Request(depth=ListParameters.Request.DEPTH_RECURSIVE))
    assert response is not None, 'ListParameters did not answer'
    declared = {item.name for _, item in all_settings()}
    assert declared <= set(response.result.names)
    assert {item.name for item in dataclasses.fields(CorrectorConfig)} <= declared


def test_describe_parameters_gives_description_type_and_range(session):
    client, _ = session
    settings = [item for _, item in all_settings()]
    response = client.call(DescribeParameters, 'corrector/describe_parameters',
                           DescribeParameters.Request(names=[item.name for item in settings]))
    assert response is not None, 'DescribeParameters did not answer'
    assert len(response.descriptors) == len(settings)
    for item, descriptor in zip(settings, response.descriptors):
        meta = item.metadata
        assert descriptor.name == item.name
        assert descriptor.description == meta['description'] and descriptor.description
        assert descriptor.type == PARAMETER_TYPES[type(item.default)], item.name
        assert descriptor.read_only == bool(meta.get('read_only')), item.name
        if isinstance(item.default, bool):
            continue
        if isinstance(item.default, int):
            (span,) = descriptor.integer_range
            assert (span.from_value, span.to_value) == (meta['low'], meta['high']), item.name
        elif isinstance(item.default, float):
            (span,) = descriptor.floating_point_range
            assert (span.from_value, span.to_value) == (meta['low'], meta['high']), item.name
        elif meta.get('choices'):
            assert all(choice in descriptor.additional_constraints
                       for choice in meta['choices'])


def test_the_params_file_is_loaded(session):
    client, _ = session
    assert get(client, ['primary_body', 'marker_alpha', 'median_kernel']) == [
        'largest_id', 0.5, CorrectorConfig().median_kernel]


@pytest.mark.parametrize('name, value, words', [
    ('median_kernel', 4, 'odd'),
    ('median_kernel', 17, 'out of range'),
    ('hand_length_m', 5.0, 'out of range'),
    ('marker_alpha', math.nan, 'out of range'),
    ('median_kernel', 'five', 'Wrong parameter type'),
    ('primary_body', 'tallest', 'one of'),
    ('body_index_mode', 'sometimes', 'one of'),
    ('state_file', '/tmp/elsewhere.json', 'read-only'),
    ('input_queue_depth', 7, 'read-only'),
])
def test_an_invalid_value_is_refused_with_its_reason_and_the_old_value_stays(
        session, name, value, words):
    client, _ = session
    before = get(client, [name])
    (result,) = set_parameters(client, parameter(name, value))
    assert not result.successful
    assert words in result.reason, result.reason
    if words != 'Wrong parameter type':  # rclpy's own type message does not name it
        assert name in result.reason, result.reason
    assert get(client, [name]) == before


def test_an_atomic_set_with_one_invalid_value_changes_nothing(session):
    client, _ = session
    before = get(client, ['hand_radius_m', 'median_kernel'])
    response = client.call(SetParametersAtomically, 'corrector/set_parameters_atomically',
                           SetParametersAtomically.Request(parameters=[
                               parameter('hand_radius_m', 0.1), parameter('median_kernel', 6)]))
    assert response is not None and not response.result.successful
    assert 'odd' in response.result.reason
    assert get(client, ['hand_radius_m', 'median_kernel']) == before


def hand_methods(client: Client, stamps: set[int]) -> list[tuple[int, str]]:
    methods = []
    for msg in client.received['skeleton_corrected/status']:
        if stamp_ns(msg) in stamps:
            for chain in ARMS.values():
                methods.append((int(msg.methods[chain.hand]), msg.reasons[chain.hand]))
    return methods


def test_set_parameters_changes_behaviour_from_the_next_frame(session, stream):
    """Core and node settings set from another node apply to the very next frame."""
    client, node = session
    frames = frames_of(stream)
    segments = [[m for frame in frames[k * SEGMENT:(k + 1) * SEGMENT] for m in frame]
                for k in range(3)]
    stamps = [{frame[0].stamp_ns for frame in frames[k * SEGMENT:(k + 1) * SEGMENT]}
              for k in range(3)]

    replay(client, segments[0])
    results = set_parameters(client, parameter('min_hand_pixels', 10000))
    assert results[0].successful, results[0].reason
    assert get(client, ['min_hand_pixels']) == [10000]
    replay(client, segments[1])
    results = set_parameters(client, parameter('publish_points', False))
    assert results[0].successful, results[0].reason
    replay(client, segments[2])

    # Segment 0 used depth centroids; segment 1 could not (too few pixels by the new limit).
    before = hand_methods(client, stamps[0])
    after = hand_methods(client, stamps[1])
    assert len(before) == len(after) == 2 * 2 * SEGMENT
    assert any(method == CorrectionStatus.DEPTH_CENTROID for method, _ in before)
    assert not any(method == CorrectionStatus.DEPTH_CENTROID for method, _ in after)
    assert any(reason == 'hand_too_few_pixels' for _, reason in after)

    # Exactly what the core gives with the change applied from segment 1's first frame on,
    # points following the YAML's largest_id policy, and none once publish_points is off.
    changed = CorrectorConfig().replace(min_hand_pixels=10000)
    expected = expected_outputs(stream, policy='largest_id', changes={SEGMENT: changed})
    for topic in expected.points:
        expected.points[topic] = [(s, p) for s, p in expected.points[topic]
                                  if s not in stamps[2]]
    assert_points_match(client, expected)
    got = [(stamp_ns(m), m.body_id) for m in client.received['skeleton_corrected']]
    assert got == [(s, b) for s, b, _ in expected.skeletons], 'skeletons keep flowing'
    for msg, (_, _, positions) in zip(client.received['skeleton_corrected'],
                                      expected.skeletons):
        np.testing.assert_allclose([(j.position.x, j.position.y, j.position.z)
                                    for j in msg.joints], positions, atol=1e-9)
    assert node.alive()
