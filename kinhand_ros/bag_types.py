"""A rosbags type store that knows ROS 2 Jazzy's messages and this project's own.

The kinhand_msgs types are registered from the package's own ``.msg`` files, so bags
written here decode with exactly the definitions the node is built from.
"""

import functools
import pathlib

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSG_DIR = pathlib.Path(__file__).resolve().parent.parent / 'kinhand_msgs' / 'msg'


def msg_dir() -> pathlib.Path:
    """Return the folder of kinhand_msgs' ``.msg`` files (source tree or installed share)."""
    if MSG_DIR.is_dir():
        return MSG_DIR
    from ament_index_python.packages import get_package_share_directory
    return pathlib.Path(get_package_share_directory('kinhand_msgs')) / 'msg'


@functools.lru_cache(maxsize=1)
def typestore() -> Typestore:
    """Return the Jazzy type store with every ``kinhand_msgs/msg/*`` type registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(msg_dir().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'kinhand_msgs/msg/{path.stem}'))
    store.register(types)
    return store
