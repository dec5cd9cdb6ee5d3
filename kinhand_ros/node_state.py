"""The corrector node's swing tables on disk: loaded at start, saved at shutdown.

Plain functions over a ``HandCorrector`` and a logger (anything with ``info``, ``warning``
and ``error``), so the node only decides when and with which file.
"""

import pathlib
from typing import Any

from kinhand_ros import conversions
from kinhand_ros.conversions import ConversionError
from kinhand_ros.core.corrector import HandCorrector


def load_swing_tables(corrector: HandCorrector, path: str, logger: Any) -> None:
    """Load the swing tables saved in ``path`` into ``corrector``; refuse a bad file clearly.

    A missing file is normal on the first start; a corrupt or foreign one leaves the
    corrector with empty tables.
    """
    try:
        text = pathlib.Path(path).read_text()
    except FileNotFoundError:
        logger.info(f'no swing tables in {path} yet; they are saved there at shutdown')
        return
    except OSError as error:
        logger.warning(f'swing tables not loaded from {path}: {error}')
        return
    try:
        state = conversions.state_from_json(text, corrector.save_state()['version'])
        corrector.load_state(state)
    except (ConversionError, ValueError, TypeError, KeyError, AttributeError) as error:
        logger.warning(f'refused swing-table file {path}: {error}; starting with empty tables')
        corrector.reset()
        return
    logger.info(f'swing tables loaded from {path}: {corrector.table_sizes()}')


def save_swing_tables(corrector: HandCorrector, path: str, logger: Any) -> None:
    """Write ``corrector``'s swing tables to ``path`` atomically (a temporary file, renamed)."""
    target = pathlib.Path(path)
    temporary = target.with_name(target.name + '.tmp')
    try:
        temporary.write_text(conversions.state_to_json(corrector.save_state()))
        temporary.replace(target)
    except OSError as error:
        logger.error(f'swing tables not saved to {path}: {error}')
        return
    logger.info(f'swing tables saved to {path}')
