"""A node's parameters declared to ROS and watched, from their one declaration
(:mod:`trms_common.parameters`): descriptors, start-up checks, live changes.
"""
from __future__ import annotations

from typing import Callable

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)

from .config import ConfigError
from .parameters import by_name


def declare_parameters(node, table) -> dict:
    """Declare the node's parameters from their one declaration (a tuple of
    :class:`trms_common.parameters.Param`) and return the values in force (the defaults
    overridden by ``--params-file`` or the container), each checked by its declaration.

    Each descriptor carries the description and unit, the accepted values in words
    (``additional_constraints``), the range when both bounds are finite, and ``read_only``
    unless the parameter is live, so ``ros2 param describe`` tells a user what it takes.
    Types stay dynamic (a YAML ``1000`` is a valid float): the declaration checks them.
    """
    values = {}
    for p in table:
        d = ParameterDescriptor(description=p.text(), additional_constraints=p.constraint(),
                                dynamic_typing=True)
        default = list(p.default) if p.kind is list else p.default
        # Declared open first, so a bad start-up value is refused in the declaration's words
        # (ConfigError naming it); then the full descriptor (range, read-only) applies.
        values[p.name] = p.check(node.declare_parameter(p.name, default, d).value)
        d = ParameterDescriptor(description=d.description, dynamic_typing=True,
                                additional_constraints=d.additional_constraints)
        if p.low is not None and p.high is not None:
            if p.kind is float:
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(p.low), to_value=float(p.high), step=0.0)]
            elif p.kind is int:
                d.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high),
                                                step=1)]
        d.read_only = not p.live
        node.set_descriptor(p.name, d)
    return values


def fixed_parameters(node, table) -> dict:
    """Declare the parameters of a node that takes no live change (:func:`declare_parameters`),
    refuse every later change with the reason (:func:`watch_parameters`), and return the values
    in force."""
    values = declare_parameters(node, table)
    watch_parameters(node, table)
    return values


def watch_parameters(node, table, validate: Callable | None = None,
                     apply: Callable | None = None) -> None:
    """Live changes the same way in every node: each changed value is checked by its
    declaration, then ``validate(values, names)`` (``values``: every live parameter with the
    change in it; may raise :class:`ConfigError`) decides, in the on-set callback; ``apply``
    (same arguments) puts an accepted change into effect after it is set. A refusal carries
    the reason. A start-up parameter is read-only (its descriptor says so) and refused by
    rclpy before these run."""
    declared = by_name(table)
    live = [p.name for p in table if p.live]

    def merged(params) -> tuple:
        names = [q.name for q in params if q.name in declared]
        values = {n: node.get_parameter(n).value for n in live}
        values.update({q.name: q.value for q in params if q.name in declared})
        return values, names

    def on_set(params) -> SetParametersResult:
        try:
            for q in params:
                p = declared.get(q.name)
                if p is None:
                    continue            # rclpy's own (use_sim_time)
                if not p.live:
                    raise ConfigError(fixed_at_start([q.name]))
                p.check(q.value)
            values, names = merged(params)
            if names and validate is not None:
                validate(values, names)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def after(params) -> None:
        values, names = merged(params)
        if names and apply is not None:
            apply({n: declared[n].check(v) for n, v in values.items()}, names)

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(after)


def fixed_at_start(names) -> str:
    """The reason a change of start-up parameters ``names`` is refused."""
    return f'{", ".join(names)}: fixed at start-up; restart the node to change'
