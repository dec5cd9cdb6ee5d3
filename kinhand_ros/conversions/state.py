"""The corrector's saved state (swing tables) to and from JSON text."""

import json
from typing import Any

from kinhand_ros.conversions.common import ConversionError

STATE_FORMAT = 'kinhand_ros.swing_tables'


def state_to_json(state: dict) -> str:
    """Return the corrector's saved state wrapped and tagged as JSON text."""
    return json.dumps({'format': STATE_FORMAT, 'state': state}, indent=1)


def state_from_json(text: str, expected_version: Any) -> dict:
    """Return the corrector state in JSON text written by ``state_to_json``.

    Raises:
        ConversionError: ``bad_state_file`` for text that is not JSON, not ours, or of
            another state version.
    """
    try:
        document = json.loads(text)
    except ValueError as error:
        raise ConversionError('bad_state_file', f'not JSON ({error})') from None
    if not isinstance(document, dict) or document.get('format') != STATE_FORMAT:
        raise ConversionError('bad_state_file', f'not a {STATE_FORMAT} file')
    state = document.get('state')
    if not isinstance(state, dict) or state.get('version') != expected_version:
        version = state.get('version') if isinstance(state, dict) else None
        raise ConversionError('bad_state_file', f'state version {version!r}, expected '
                              f'{expected_version!r}')
    return state
