"""conversions.state: the corrector's saved state to and from JSON text."""

import pytest

from kinhand_ros import conversions
from kinhand_ros.conversions import ConversionError


def test_state_json_round_trips():
    state = {'version': 1, 'bodies': {'7': {'left': {'table': {'bins': 90, 'entries': []}}}}}
    assert conversions.state_from_json(conversions.state_to_json(state), 1) == state


@pytest.mark.parametrize('text, words', [
    ('{ not json', 'not JSON'),
    ('[1, 2]', 'not a kinhand_ros.swing_tables file'),
    ('{"format": "someone.else", "state": {}}', 'not a kinhand_ros.swing_tables file'),
    ('{"format": "kinhand_ros.swing_tables", "state": {"version": 999}}', 'state version 999'),
    ('{"format": "kinhand_ros.swing_tables", "state": 5}', 'state version None'),
])
def test_corrupt_or_foreign_state_files_are_refused(text, words):
    with pytest.raises(ConversionError, match=words) as error:
        conversions.state_from_json(text, 1)
    assert error.value.code == 'bad_state_file'
