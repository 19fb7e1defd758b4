"""Object positions read off the plant, as one vector, in C++ systems.

A free body's position is part of its model instance's state ([quaternion,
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
    mux = builder.AddNamedSystem(
        "object_positions", Multiplexer([3] * len(bodies))
    )
    for i, (body, position) in enumerate(zip(bodies, placements, strict=True)):
        name = f"object_positions.{i}.{body.name()}"
        if body.is_floating_base_body():
            # A one-body model instance: state [q_wxyz, p_WB, w, v].
            instance = body.model_instance()
            select = np.zeros((3, plant.num_multibody_states(instance)))
            select[:, 4:7] = np.eye(3)
            gain = builder.AddNamedSystem(name, MatrixGain(select))
            builder.Connect(
                plant.get_state_output_port(instance), gain.get_input_port()
            )
            source = gain.get_output_port()
        else:
            source = builder.AddNamedSystem(
                name, ConstantVectorSource(np.asarray(position, dtype=float))
            ).get_output_port()
        builder.Connect(source, mux.get_input_port(i))
    return mux.get_output_port()
