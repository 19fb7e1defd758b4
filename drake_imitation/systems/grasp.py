"""When the gripper holds an object, as a Drake system, and the weld that
holds it.

The grasp rule: an object is grasped when the gripper command closes
(crosses 0.5 upwards) while the object's origin is within `reach` of the end
effector; it is held while the command stays closed; it is released when
the command opens, and dropped if it is ever found more than
`break_distance` from where the grip holds it (a weld pushed apart by a
collision).

A held object is rigidly fixed to the hand, like a firm grip of fingers
that are not simulated themselves: as they close they draw the object's
origin onto the end effector's point (at most `reach` away, at
`DRAW_SPEED`), keeping the object's rotation relative to the hand as it
was; then it moves and turns
with the hand (a tilting wrist tilts the cup).

The hold is a weld constraint of the plant (SAP): per graspable object, a
1 g proxy body without geometry hangs on the hand by a locked
`QuaternionFloatingJoint`, and a weld constraint, inactive until a grasp,
joins the proxy and the object. At a grasp, the proxy's joint is set to
the measured hand-to-object pose and the weld activated, and the grip
pose then draws the object in; at a release or a drop the weld is
deactivated. A weld's own poses cannot change after Finalize; the proxy's
joint can, per Context.

A LeafSystem cannot change the plant's state or parameters from its
events: `GraspLatch` decides (its discrete state) and `GraspLatch.apply`
brings a plant Context in line with it, called by the simulation loop
between steps: `advance_with_grip` (which `station.Station.advance`
calls) does.
"""

import dataclasses
import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.tree import QuaternionFloatingJoint, SpatialInertia
from pydrake.systems.framework import LeafSystem

from drake_imitation.core.tasks.carrying import DRAW_SPEED, choose_grasped

# Discrete state layout: the held object (-1: none), the counts, the
# command at the previous update, and the grip's hand-to-object pose
# X_HO (position, quaternion wxyz) of the held object.
_HELD, _GRASPS, _DROPS, _PREVIOUS = 0, 1, 2, 3
_POSITION, _QUAT = slice(4, 7), slice(7, 11)

#: Mass (kg) and radius (m, of the solid sphere's inertia) of a proxy.
PROXY_MASS, PROXY_RADIUS = 0.001, 0.01


@dataclasses.dataclass
class GraspWelds:
    """The plant elements of the grip (see `add_grasp_welds`).

    Attributes:
        plant: The MultibodyPlant.
        hand: The hand body.
        objects: The object bodies, in the latch's order.
        joints: Per object, the proxy's `QuaternionFloatingJoint` on the
            hand (locked by `GraspLatch.apply`), or None for an object that
            cannot be grasped.
        welds: Per object, the ConstraintId of the weld proxy <-> object,
            or None.
    """

    plant: object
    hand: object
    objects: list
    joints: list
    welds: list


def add_grasp_welds(plant, hand, objects):
    """Adds the grip's proxies and weld constraints to a plant (before
    Finalize; the plant must use the SAP contact solver).

    The proxies are in one model instance, "grasp_proxies", without gravity
    (the arm's is compensated ideally, and a proxy is part of the hand).

    Args:
        plant: The MultibodyPlant.
        hand: The Body the end-effector frame is fixed to.
        objects: list of (Body, graspable bool), in the latch's order.

    Returns:
        A `GraspWelds`.
    """
    instance = None
    joints, welds = [], []
    for body, graspable in objects:
        if not graspable:
            joints.append(None)
            welds.append(None)
            continue
        if instance is None:
            instance = plant.AddModelInstance("grasp_proxies")
            plant.set_gravity_enabled(instance, False)
        name = f"{plant.GetModelInstanceName(body.model_instance())}"
        name = f"{name}_{body.name()}"
        proxy = plant.AddRigidBody(
            f"{name}_proxy",
            instance,
            SpatialInertia.SolidSphereWithMass(PROXY_MASS, PROXY_RADIUS),
        )
        joints.append(
            plant.AddJoint(
                QuaternionFloatingJoint(
                    f"{name}_grip", hand.body_frame(), proxy.body_frame()
                )
            )
        )
        welds.append(
            plant.AddWeldConstraint(
                proxy, RigidTransform(), body, RigidTransform()
            )
        )
    return GraspWelds(
        plant=plant,
        hand=hand,
        objects=[b for b, _ in objects],
        joints=joints,
        welds=welds,
    )


class GraspLatch(LeafSystem):
    """Holds objects in the gripper by the grasp rule above.

    .. pydrake_system::

        name: GraspLatch
        input_ports:
        - body_poses
        - gripper_command
        output_ports:
        - held_objects

    `held_objects` has one entry per object (in the given order), 1.0 for
    the object held: a discrete state of its own, output as it is (no
    Python call per evaluation). The state counts grasps and drops (see
    `grasps`, `drops`) and keeps the grip's hand-to-object pose.

    Args:
        hand_body: BodyIndex of the body the end-effector frame is fixed to.
        X_HT: RigidTransform of the end-effector frame in that body.
        objects: list of (BodyIndex, graspable bool), in the order of the
            relations.
        config: a `scenario.GraspConfig`.
        update_period: seconds between evaluations of the grasp rule.
        welds: The `GraspWelds` that `apply` sets (None: a latch alone,
            that only decides).
    """

    #: Seconds between evaluations of the grasp rule, unless given.
    DEFAULT_UPDATE_PERIOD = 0.005

    def __init__(
        self,
        hand_body,
        X_HT,
        objects,
        config,
        update_period=DEFAULT_UPDATE_PERIOD,
        welds=None,
    ):
        LeafSystem.__init__(self)
        self._hand = hand_body
        self._X_HT = X_HT
        self._p_HT = np.array(X_HT.translation())
        self._last_grip = (None, None)  # (state bytes, X_HO): `_kept_grip`
        self._objects = list(objects)
        self._config = config
        self._welds = welds
        self.update_period = float(update_period)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._command = self.DeclareVectorInputPort("gripper_command", 1)
        initial = np.zeros(11)
        initial[_HELD] = -1.0
        initial[_QUAT] = [1.0, 0.0, 0.0, 0.0]
        self._state = self.DeclareDiscreteState(initial)
        # `held_objects` is a state of its own, kept in line with _HELD,
        # and output as it is (no Python call per evaluation).
        self._flags = self.DeclareDiscreteState(len(self._objects))
        self.DeclarePeriodicDiscreteUpdateEvent(
            update_period, 0.0, self._Update
        )
        self.DeclareStateOutputPort("held_objects", self._flags)

    def _tool_pose(self, poses):
        return poses[int(self._hand)] @ self._X_HT

    def _Update(self, context, discrete_state):
        # `discrete_state` starts as a copy of the state, changed in place;
        # the body poses are read only when the rule needs them (while
        # holding, or as the command closes).
        x = discrete_state.get_mutable_value(self._state)
        closed = self._command.Eval(context)[0] >= 0.5
        before = held = int(x[_HELD])
        if held >= 0:
            if not closed:
                held = -1
            elif _offset(
                self._kept_grip(x),
                self._poses.Eval(context),
                self._hand,
                self._objects[held][0],
            ) > (self._config.break_distance):
                held = -1
                x[_DROPS] += 1
        elif closed and x[_PREVIOUS] < 0.5:
            poses = self._poses.Eval(context)
            held = choose_grasped(
                self._tool_pose(poses).translation(),
                [poses[int(body)].translation() for body, _ in self._objects],
                [graspable for _, graspable in self._objects],
                self._config.reach,
            )
            if held >= 0:
                x[_GRASPS] += 1
                _set_grip(x, poses, self._hand, self._objects[held][0])
        x[_HELD] = held
        x[_PREVIOUS] = 1.0 if closed else 0.0
        if held != before:
            discrete_state.get_mutable_vector(self._flags).SetFromVector(
                self._flags_of(held)
            )

    def _kept_grip(self, x):
        """`_grip(x)`, kept while the grip in the state stays the same (it
        changes only at a grasp and while the fingers draw the object in;
        the break check reads it at every update). Read only."""
        key = x[_POSITION.start : _QUAT.stop].tobytes()
        if self._last_grip[0] != key:
            self._last_grip = (key, _grip(x))
        return self._last_grip[1]

    def _flags_of(self, held):
        flags = np.zeros(len(self._objects))
        if held >= 0:
            flags[held] = 1.0
        return flags

    def held(self, context):
        """Index of the object held in this system's `context`, -1: none."""
        return int(context.get_discrete_state(self._state).get_value()[_HELD])

    def grip_pose(self, context):
        """The hand-to-object pose X_HO the grip holds (or last held)."""
        return _grip(context.get_discrete_state(self._state).get_value())

    def set_held(self, context, index):
        """Makes object `index` the held one in `context` (-1: none), as
        if it had been grasped there, in its pose relative to the hand in
        `body_poses` now: to start a run, a test or a benchmark mid-carry.
        Counts no grasp. In a simulated diagram, `apply` then welds it.

        Raises:
            IndexError: for an index that is not an object's or -1.
        """
        if not -1 <= index < len(self._objects):
            raise IndexError(
                f"object {index} of {len(self._objects)} (or -1 for none)"
            )
        state = context.get_mutable_discrete_state(self._state)
        x = state.get_value().copy()
        x[_HELD] = float(index)
        if index >= 0:
            poses = self._poses.Eval(context)
            _set_grip(x, poses, self._hand, self._objects[index][0])
        state.SetFromVector(x)
        context.get_mutable_discrete_state(self._flags).SetFromVector(
            self._flags_of(index)
        )

    def grasps(self, context):
        """Number of grasps so far in this system's `context`."""
        return int(context.get_discrete_state(self._state).get_value()[_GRASPS])

    def drops(self, context):
        """Number of times a held object was found out of the grip."""
        return int(context.get_discrete_state(self._state).get_value()[_DROPS])

    def apply(self, root_context):
        """Brings the plant in `root_context` in line with the latch there:
        the held object's weld active, with the proxy at the grip pose
        (also kept as the latch's grip pose: at the grasp the object's pose
        relative to the hand measured then, its origin then drawn onto the
        end effector's point at `DRAW_SPEED`),
        every other weld inactive, the proxies' joints locked (a locked
        joint's dofs leave the dynamics: the arm does not see the
        proxies' tiny inertias).

        Call it between simulation steps (the latch decides at its update
        events, the plant follows at the next call); `advance_with_grip`
        does, every `update_period`.

        Raises:
            RuntimeError: for a latch built without `welds`.
        """
        w = self._welds
        if w is None:
            raise RuntimeError("this GraspLatch was built without welds")
        plant = w.plant
        plant_context = plant.GetMyMutableContextFromRoot(root_context)
        context = self.GetMyMutableContextFromRoot(root_context)
        held = self.held(context)
        for i, (joint, weld) in enumerate(zip(w.joints, w.welds, strict=True)):
            if joint is None:
                continue
            if not joint.is_locked(plant_context):
                joint.Lock(plant_context)
            active = plant.GetConstraintActiveStatus(plant_context, weld)
            if i == held and not active:
                X_WH = plant.EvalBodyPoseInWorld(plant_context, w.hand)
                X_WO = plant.EvalBodyPoseInWorld(plant_context, w.objects[i])
                self._set_grip(
                    context, joint, plant_context, X_WH.InvertAndCompose(X_WO)
                )
                plant.SetConstraintActiveStatus(plant_context, weld, True)
            elif i == held:
                # The fingers draw the object onto the end effector's
                # point, DRAW_SPEED at most (the grip's translation is
                # the state's: the pose is built only while drawing).
                x = context.get_discrete_state(self._state).get_value()
                gap = self._p_HT - x[_POSITION]
                distance = np.linalg.norm(gap)
                if distance > 1e-9:
                    X_HO = _grip(x)
                    step = min(1.0, DRAW_SPEED * self.update_period / distance)
                    X_HO.set_translation(X_HO.translation() + step * gap)
                    self._set_grip(context, joint, plant_context, X_HO)
            elif i != held and active:
                plant.SetConstraintActiveStatus(plant_context, weld, False)

    def _set_grip(self, context, joint, plant_context, X_HO):
        """The grip pose X_HO: on the proxy's joint, and in the state."""
        joint.SetPose(plant_context, X_HO)
        state = context.get_mutable_discrete_state(self._state)
        x = state.get_value().copy()
        x[_POSITION] = X_HO.translation()
        x[_QUAT] = X_HO.rotation().ToQuaternion().wxyz()
        state.SetFromVector(x)


def advance_with_grip(simulator, latch, t, on_time=None):
    """`simulator.AdvanceTo(t)` in steps of the latch's update period, with
    `latch.apply` on the simulator's (root) Context before each step and at
    the end: the plant's welds follow the latch's decisions within one
    period (and a new Context's welds, active by default, are switched
    off before the first step). `on_time`, if given, is called with the
    simulated time after each step (progress; it does not touch the
    simulation)."""
    period = latch.update_period
    context = simulator.get_mutable_context()
    while True:
        now = context.get_time()
        latch.apply(context)
        if now >= t:
            return
        k = math.floor(now / period + 1e-6) + 1
        simulator.AdvanceTo(min(t, k * period))
        if on_time is not None:
            on_time(context.get_time())


def _grip(x):
    q = x[_QUAT]
    return RigidTransform(Quaternion(q / np.linalg.norm(q)), x[_POSITION])


def _set_grip(x, poses, hand, body):
    """Writes the pose of `body` relative to `hand` into the state `x`."""
    X_HO = poses[int(hand)].InvertAndCompose(poses[int(body)])
    x[_POSITION] = X_HO.translation()
    x[_QUAT] = X_HO.rotation().ToQuaternion().wxyz()


def _offset(X_HO, poses, hand, body):
    """Distance of the object's origin from where the grip X_HO holds it,
    m."""
    p_WG = (poses[int(hand)] @ X_HO).translation()
    return float(np.linalg.norm(poses[int(body)].translation() - p_WG))
