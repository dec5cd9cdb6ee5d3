"""Settings to ROS parameters: the descriptor (description, range) of a setting."""

import dataclasses

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

_INT64_MIN, _INT64_MAX = -2**63, 2**63 - 1


def parameter_descriptor(item: dataclasses.Field, read_only: bool = False) -> ParameterDescriptor:
    """Return the ParameterDescriptor of a field declared with ``setting()``.

    The description and range come from the field's metadata; strings list their choices
    in ``additional_constraints``.
    """
    meta = item.metadata
    descriptor = ParameterDescriptor(name=item.name, description=meta.get('description', ''),
                                     read_only=read_only)
    low, high = meta.get('low'), meta.get('high')
    constraints = []
    if isinstance(item.default, bool):
        pass
    elif isinstance(item.default, int):
        descriptor.integer_range = [IntegerRange(
            from_value=int(low) if low is not None else _INT64_MIN,
            to_value=int(high) if high is not None else _INT64_MAX, step=0)]
        if meta.get('odd'):
            constraints.append('odd')
    elif isinstance(item.default, float):
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(low) if low is not None else float('-inf'),
            to_value=float(high) if high is not None else float('inf'), step=0.0)]
    if meta.get('choices'):
        constraints.append('one of: ' + ', '.join(meta['choices']))
    descriptor.additional_constraints = '; '.join(constraints)
    return descriptor
