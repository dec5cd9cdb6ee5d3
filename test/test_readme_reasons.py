"""Every reason the core names in its code is in the README's table of reasons.

A user reads a joint's reason in the status message and looks it up in the README. The
reasons are found in the core's source: the string given as the reason to ``estimate``,
``JointEstimate`` and ``tracker_estimate`` (directly, through a module constant, or in
either branch of a conditional), and every module constant whose name ends in ``REASON``.
Reasons made at run time from other strings are not seen here.
"""

import ast
import pathlib
import re

REPO = pathlib.Path(__file__).resolve().parents[1]
CORE = REPO / 'kinhand_ros' / 'core'
# The reason argument's position in each call.
REASON_ARGUMENT = {'estimate': 2, 'JointEstimate': 2, 'tracker_estimate': 3}


def _constants(tree: ast.Module) -> dict[str, str]:
    """The module's top-level string constants."""
    found = {}
    for node in tree.body:
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant)
                and isinstance(node.value.value, str)):
            found.update({target.id: node.value.value for target in node.targets
                          if isinstance(target, ast.Name)})
    return found


def _strings(node: ast.AST, constants: dict[str, str]) -> set[str]:
    """The strings an expression can be: constants, named constants, either branch."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return {node.value}
    if isinstance(node, ast.Name) and node.id in constants:
        return {constants[node.id]}
    if isinstance(node, ast.IfExp):
        return _strings(node.body, constants) | _strings(node.orelse, constants)
    return set()


def core_reasons() -> dict[str, str]:
    """Each reason the core's source names, with a module that names it."""
    reasons = {}
    for path in sorted(CORE.glob('*.py')):
        tree = ast.parse(path.read_text())
        constants = _constants(tree)
        named = {value for name, value in constants.items() if name.endswith('REASON')}
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            function = node.func.id if isinstance(node.func, ast.Name) else getattr(
                node.func, 'attr', '')
            position = REASON_ARGUMENT.get(function)
            if position is None:
                continue
            arguments = node.args[position:position + 1] + [
                keyword.value for keyword in node.keywords if keyword.arg == 'reason']
            for argument in arguments:
                named |= _strings(argument, constants)
        reasons.update({reason: path.name for reason in named if reason})
    return reasons


def readme_reasons() -> set[str]:
    """The reasons in the README's table of reasons (its rows' first cells)."""
    text = (REPO / 'README.md').read_text()
    cells = [line.split('|')[1] for line in text.splitlines() if line.startswith('| `')]
    return {name for cell in cells for name in re.findall(r'`([a-z_]+)`', cell)}


def test_the_core_names_reasons():
    reasons = core_reasons()
    # The search is incomplete by design, but it must see the common ones.
    assert {'tracker_disagrees', 'wrist_on_arm', 'hands_split', 'frozen_guess_hand'} <= set(
        reasons), sorted(reasons)


def test_every_reason_of_the_core_is_in_the_readme():
    documented = readme_reasons()
    missing = {reason: module for reason, module in core_reasons().items()
               if reason not in documented}
    assert not missing, f'reasons not in the README table (add a row): {missing}'
