"""Object positions and rotations read off the plant, as vectors, in C++
systems.

A free body's pose is part of its model instance's state ([quaternion,
position, velocities]); a welded body's never changes. Selecting the former
with a `MatrixGain` and holding the latter in a `ConstantVectorSource`, then
stacking them, keeps this off the Python path that runs every step.
"""

import numpy as np
from pydrake.systems.primitives import (
    ConstantVectorSource,
    MatrixGain,
    Multiplexer,
)


def add_object_positions(builder, plant, bodies, placements):
    """Adds systems that output the bodies' world positions, stacked.

    Args:
        builder: The DiagramBuilder holding `plant` (finalized).
        plant: The MultibodyPlant.
        bodies: Bodies whose origin positions are wanted, in output order;
            each is either a floating body or welded to the world.
        placements: (3,) world position of each welded body, same order.

    Returns:
        The output port with the 3 * len(bodies) stacked positions.
    """
    return _add_stacked(
        builder, plant, bodies, placements, slice(4, 7), "object_positions"
    )


def add_object_quaternions(builder, plant, bodies, quaternions):
    """Adds systems that output the bodies' world rotations as quaternions
    (w, x, y, z), stacked.

    Args:
        builder, plant, bodies: as for `add_object_positions`.
        quaternions: (4,) world rotation of each welded body, same order.

    Returns:
        The output port with the 4 * len(bodies) stacked quaternions.
    """
    return _add_stacked(
        builder, plant, bodies, quaternions, slice(0, 4), "object_quaternions"
    )


def _add_stacked(builder, plant, bodies, constants, columns, name):
    """One vector of the bodies' state entries `columns` (of a one-body
    model instance's state [q_wxyz, p_WB, w, v]), or the constant for a
    welded body, stacked in `name`."""
    size = columns.stop - columns.start
    mux = builder.AddNamedSystem(name, Multiplexer([size] * len(bodies)))
    for i, (body, constant) in enumerate(zip(bodies, constants, strict=True)):
        part = f"{name}.{i}.{body.name()}"
        if body.is_floating_base_body():
            instance = body.model_instance()
            select = np.zeros((size, plant.num_multibody_states(instance)))
            select[:, columns] = np.eye(size)
            gain = builder.AddNamedSystem(part, MatrixGain(select))
            builder.Connect(
                plant.get_state_output_port(instance), gain.get_input_port()
            )
            source = gain.get_output_port()
        else:
            source = builder.AddNamedSystem(
                part, ConstantVectorSource(np.asarray(constant, dtype=float))
            ).get_output_port()
        builder.Connect(source, mux.get_input_port(i))
    return mux.get_output_port()
