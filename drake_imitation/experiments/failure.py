"""Why a run failed, from what it measured and logged (`failure_reason`).

A failed run's metrics.json says why in `failure_reason`: the first of
these that holds, with what the log shows.

- a collision: an obstacle touched (which robot body, how deep), or the
  arm driven into the table or into itself (which bodies, how deep,
  when);
- a grasp missed: the gripper closed but never held the object (the end
  effector's closest approach to it against the grasp's reach);
- the object dropped, never released, tilted, or placed off the goal;
- the board not covered enough, or the obstacle's area wiped.

Beside the first reason, `failure_details` lists what else the log shows:
each joint that stayed at a limit (which, which limit, for how long), each
joint that stalled (far from the controller's command: which, when, for
how long), and the relation followed worst (which, when, its Mahalanobis
distance to the learned Gaussian).
"""

import numpy as np

# The arm's contact with the static scene or itself: noted in the details
# from this depth, the failure's reason from this one, metres.
CONTACT_NOTED_M = 0.0005
CONTACT_FAILS_M = 0.005
# A joint within this of a limit is at it, rad.
AT_LIMIT_RAD = 1e-3
# A relation farther than this many standard deviations (Mahalanobis
# distance) from its learned mean is not followed.
NOT_FOLLOWED_SIGMA = 3.0


def joints_at_limits(log, kinematics, names):
    """(name, "lower"/"upper", seconds) of each joint that stayed at a
    limit for at least a tenth of a second."""
    dt = np.diff(log.time, append=log.time[-1])
    out = []
    for j, name in enumerate(names):
        for side, limit in (
            ("lower", kinematics.position_lower_limits[j]),
            ("upper", kinematics.position_upper_limits[j]),
        ):
            if not np.isfinite(limit):
                continue
            at = np.abs(log.joints[:, j] - limit) <= AT_LIMIT_RAD
            seconds = float(dt[at].sum())
            if seconds >= 0.1:
                out.append((name, side, seconds))
    return out


# A joint is stalled when, over STALL_S, the controller asked it to move at
# least STALL_RAD in all and it moved less than STALL_FRACTION of that.
STALL_RAD = 0.05
STALL_S = 0.3
STALL_FRACTION = 0.2


def stalled_joints(commands, names):
    """(name, start s, seconds, asked rad) of each joint the controller kept
    asking to move while it did not (held by a contact, or too weak): its
    first stalled stretch of STALL_S.

    The controller commands the measured q plus a step, so the command is
    never far from the joint: what shows a stall is the steps asked for
    adding up while the joint stays where it is.

    Args:
        commands: (times (N,), measured q (N, m), commanded q (N, m)) of
            the controller's updates (`RelationController.commands`).
        names: The joints' names, in position order.
    """
    times, measured, commanded = commands
    if len(times) < 2:
        return []
    asked = np.cumsum(commanded - measured, axis=0)
    span = max(1, int(round(STALL_S / np.median(np.diff(times)))))
    out = []
    for j, name in enumerate(names):
        for k in range(len(times) - span):
            wanted = asked[k + span, j] - asked[k, j]
            moved = measured[k + span, j] - measured[k, j]
            if abs(wanted) >= STALL_RAD and abs(moved) < STALL_FRACTION * abs(
                wanted
            ):
                seconds = float(times[k + span] - times[k])
                out.append((name, float(times[k]), seconds, float(abs(wanted))))
                break
    return out


def worst_relation(log, model):
    """(name, model time s, Mahalanobis distance) of the relation the
    reproduction followed worst, or None without relations."""
    worst = None
    t = np.clip(log.time, 0.0, model.duration)
    for name, track in model.relations.items():
        if name not in log.objects:
            continue
        relation = log.objects[name] - log.end_effector
        d = np.sqrt(
            np.sum((relation - track.mean(t)) ** 2 / track.variance(t), axis=1)
        )
        k = int(np.argmax(d))
        if worst is None or d[k] > worst[2]:
            worst = (name, float(t[k]), float(d[k]))
    return worst


def _pick_and_place_reason(scenario, run, metrics):
    demo = scenario.demonstration
    carried, goal = demo.carried, demo.goal
    log = run["log"]
    if metrics.get("grasps", 0) == 0:
        gap = np.linalg.norm(log.objects[carried] - log.end_effector, axis=1)
        return (
            f"grasp missed: the end effector came no nearer than "
            f"{gap.min() * 100:.1f} cm to the {carried}'s centre (a grasp "
            f"needs {scenario.grasp.reach * 100:.1f} cm)"
        )
    if metrics.get("drops", 0):
        return (
            f"the {carried} was dropped (pushed more than "
            f"{scenario.grasp.break_distance * 100:.0f} cm out of the grip)"
        )
    if not metrics.get("released", True):
        return f"the {carried} was never released"
    tolerance = scenario.success
    if metrics["tilt_deg"] > tolerance.upright_tolerance_deg:
        return (
            f"the {carried} stands tilted {metrics['tilt_deg']:.0f} deg "
            f"(at most {tolerance.upright_tolerance_deg:.0f})"
        )
    if metrics.get("placement_height_error_m", 0.0) > 0.01:
        return (
            f"the {carried} is not on the {goal}: "
            f"{metrics['placement_height_error_m'] * 100:.1f} cm off in "
            f"height"
        )
    return (
        f"the {carried} was placed {metrics['placement_error_m'] * 100:.1f} "
        f"cm from the {goal} (at most "
        f"{tolerance.placement_tolerance * 100:.1f} cm)"
    )


def _whiteboard_reason(scenario, metrics):
    if metrics.get("obstacle_area_contact_fraction", 0.0) > 0:
        return (
            f"the sponge wiped {metrics['obstacle_area_contact_fraction']:.0%}"
            f" of the obstacle's area"
        )
    return (
        f"the sponge covered {metrics['coverage']:.0%} of the board (at "
        f"least {scenario.success.min_coverage:.0%}; in contact "
        f"{metrics['contact_fraction']:.0%} of the time)"
    )


def failure_reason(scenario, run, metrics, model=None):
    """(reason, details) of a failed run; (None, []) for a success.

    Args:
        scenario: The `Scenario` run.
        run: What `run_reproduction` returned (station, context, log).
        metrics: The run's metrics so far (`metrics.measure`).
        model: The `TaskModel` reproduced, for the relations (optional).
    """
    if metrics.get("success"):
        return None, []
    details = []
    station = run["station"]
    plant = station.kinematics.plant
    joints = sorted(
        (plant.get_joint(i) for i in plant.GetJointIndices()),
        key=lambda j: j.position_start(),
    )
    names = [j.name() for j in joints if j.num_positions() == 1]
    for name, side, seconds in joints_at_limits(
        run["log"], station.kinematics, names
    ):
        details.append(f"joint {name} at its {side} limit for {seconds:.1f} s")
    controller = run.get("controller")
    if controller is not None:
        commands = controller.commands(run["context"])
        for name, start, seconds, wanted in stalled_joints(commands, names):
            details.append(
                f"joint {name} stalled: asked to move {wanted:.2f} rad over "
                f"{seconds:.1f} s from t = {start:.2f} s, it did not"
            )
    if model is not None:
        worst = worst_relation(run["log"], model)
        if worst is not None and worst[2] > NOT_FOLLOWED_SIGMA:
            details.append(
                f"relation {worst[0]} not followed: {worst[2]:.1f} sigma "
                f"from the learned mean at t = {worst[1]:.2f} s"
            )
    clearance = metrics.get("clearance_per_link_m") or {}
    touched = {b: d for b, d in clearance.items() if d <= 0}
    contact = station.contacts.worst(run["context"])
    if contact is not None and contact[1] > CONTACT_NOTED_M:
        (a, b), depth, when = contact
        details.append(
            f"{a} and {b} in contact, {depth * 1000:.1f} mm deep at "
            f"t = {when:.2f} s"
        )
    if touched:
        body = min(touched, key=touched.get)
        reason = (
            f"collision: {body} touched an obstacle "
            f"({-touched[body] * 1000:.1f} mm deep)"
        )
    elif contact is not None and contact[1] >= CONTACT_FAILS_M:
        (a, b), depth, when = contact
        reason = (
            f"collision: {a} and {b} ({depth * 1000:.1f} mm deep at "
            f"t = {when:.2f} s)"
        )
    elif scenario.task == "whiteboard":
        reason = _whiteboard_reason(scenario, metrics)
    else:
        reason = _pick_and_place_reason(scenario, run, metrics)
    return reason, details
