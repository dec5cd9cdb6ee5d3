"""Repair the CMake exports of the ROS 2 PyPI wheels inside a virtualenv.

The wheels were built in a manylinux container whose Python lives under
``/opt/python/cpXY-cpXY``; their exported CMake targets name that include path,
so any downstream ``rosidl_generate_interfaces`` build fails at CMake's
generate step. This rewrites those paths, only below the given prefix, to the
include directories of the Python and numpy that the virtualenv really uses.
It is idempotent: a second run finds nothing to change.
"""

import pathlib
import re
import sys
import sysconfig

import numpy

BUILD_PREFIX = re.compile(r'/opt/python/cp3\d+-cp3\d+')


def repair(prefix: pathlib.Path) -> int:
    """Rewrite the foreign paths in every CMake file under ``prefix/share``.

    Args:
        prefix: the virtualenv (the ROS prefix).

    Returns:
        The number of files changed.
    """
    python_include = sysconfig.get_paths()['include']
    numpy_include = numpy.get_include()
    replacements = [
        (re.compile(BUILD_PREFIX.pattern + r'/lib/python3\.\d+/site-packages/numpy/_core/include'),
         numpy_include),
        (re.compile(BUILD_PREFIX.pattern + r'/include/python3\.\d+'), python_include),
    ]
    changed = 0
    for path in sorted((prefix / 'share').glob('*/cmake/*.cmake')):
        text = path.read_text()
        if not BUILD_PREFIX.search(text):
            continue
        for pattern, real in replacements:
            text = pattern.sub(real, text)
        path.write_text(text)
        changed += 1
    return changed


def main() -> int:
    prefix = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix).resolve()
    changed = repair(prefix)
    print(f'repair_wheel_cmake: {changed} CMake file(s) repaired under {prefix}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
