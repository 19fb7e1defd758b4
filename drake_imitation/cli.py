"""The `drake-imitation` command line: a thin layer over the library.

    drake-imitation simulate SCENARIO.yaml --out DIR [--meshcat] [--no-page]
    drake-imitation learn DEMO ... -o MODEL.npz [--bag-mapping MAP.yaml]
                          [--resample RATE_HZ] [--no-align] [--overwrite]
    drake-imitation reproduce SCENARIO.yaml --model MODEL.npz --out DIR
    drake-imitation check-arm SCENARIO.yaml
    drake-imitation import-arm MODEL --out DIR [--srdf SRDF] [--no-derive]
    drake-imitation sweep SCENARIO.yaml --set KEY=V1,V2 --seeds N --out DIR
    drake-imitation capture VIDEO --camera CAMERA.yaml --rig RIG.yaml -o DIR
                            [--segments A:B,...] [--grasps CSV] [--rate HZ]
    drake-imitation markers --rig RIG.yaml -o SHEET.pdf
    drake-imitation inspect MODEL.npz [--plot PNG] [--overwrite]
    drake-imitation calibrate IMAGES... --board SPEC -o CAMERA.yaml
                              [--free-k3] [--overwrite]
    drake-imitation bench [--json] [--repeats N]
    drake-imitation experiments --out DIR [--quick] [--only NAMES] [--workers N]
    drake-imitation report OUT

Errors in the user's input print one line naming what is wrong and where,
and exit with status 2; nothing half-written is left behind. Stdout is the
command's result (the metrics); what a long command is doing goes to
stderr (`experiments.progress`; `--quiet` silences it), and Drake's INFO
lines only with `--verbose`.
"""

import argparse
import json
import math
import signal
import sys
import traceback

from drake_imitation.core.io.atomic_files import (
    check_output_file,
    check_output_folder,
)
from drake_imitation.errors import ImitationError, PlanningError, Terminated
from drake_imitation.experiments import progress
from drake_imitation.experiments.model_summary import describe

NO_PAGE = (
    "do not write index.html, the run's self-contained page (metrics "
    "against the success rule, provenance, figures, relations, replay)"
)


def _simulate(args):
    from drake_imitation.experiments.experiment import simulate
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import scenario_inputs
    from drake_imitation.station.reach import check_reach

    check_output_folder(args.out, args.overwrite, inputs=[args.scenario])
    scenario = load_scenario(args.scenario)
    check_output_folder(
        args.out, args.overwrite, inputs=scenario_inputs(scenario)
    )
    check_reach(scenario)  # an arm that cannot do the task says so now
    meshcat = _live_meshcat() if args.meshcat else None
    metrics = simulate(
        scenario,
        args.out,
        meshcat=meshcat,
        overwrite=args.overwrite,
        page=not args.no_page,
    )
    _print_metrics(metrics, args.out)
    if meshcat is not None:
        _serve(meshcat)
    return 0 if metrics["success"] else 1


def _reproduce(args):
    from drake_imitation.core.relations import TaskModel
    from drake_imitation.experiments.experiment import (
        check_model_fits,
        reproduce_saved,
    )
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import scenario_inputs
    from drake_imitation.station.reach import check_reach

    check_output_folder(
        args.out, args.overwrite, inputs=[args.scenario, args.model]
    )
    scenario = load_scenario(args.scenario)
    inputs = [*scenario_inputs(scenario), args.model]
    check_output_folder(args.out, args.overwrite, inputs=inputs)
    model = TaskModel.load(args.model)
    check_model_fits(scenario, model, f"--model {args.model}", args.scenario)
    check_reach(scenario)
    meshcat = _live_meshcat() if args.meshcat else None
    metrics = reproduce_saved(
        scenario,
        model,
        args.out,
        meshcat=meshcat,
        overwrite=args.overwrite,
        inputs=inputs,
        model_file=args.model,
        page=not args.no_page,
    )
    _print_metrics(metrics, args.out)
    if meshcat is not None:
        _serve(meshcat)
    return 0 if metrics["success"] else 1


def _capture(args):
    from drake_imitation.core.capture.video_capture import (
        CaptureSettings,
        capture_to_folder,
    )

    gripper = "annotations" if args.grasps else args.gripper
    settings = CaptureSettings(
        rate=args.rate,
        segments=args.segments,
        pauses=not args.whole,
        pause_s=args.pause,
        gripper=gripper,
        grasps=args.grasps,
    )
    bar = _FrameProgress()
    try:
        result = capture_to_folder(
            args.video,
            args.camera,
            args.rig,
            args.output,
            settings,
            timestamps=args.timestamps,
            fps=args.fps,
            overwrite=args.overwrite,
            progress=bar,
        )
    finally:
        bar.close()
    report = result.report
    for r in report["demonstrations"]:
        lost = ", ".join(
            f"{n} {f:.0%}" for n, f in r["compound_lost_fraction"].items()
        )
        print(
            f"{r['file']}: video {r['video_start_s']:.2f}-"
            f"{r['video_end_s']:.2f} s, {r['frames']} frames "
            f"({r['frames_lost']} lost), gripper closed "
            f"{r['grasped_s']:.1f} s; not seen: {lost}"
        )
    pose = report["camera_pose"]
    print(
        f"camera pose from world markers {pose['marker_ids']} "
        f"({pose['rms_px']:.2f} px); {report['frames_per_s']:.1f} frames/s"
    )
    print(f"outputs: {args.output}")
    return 0


def _markers(args):
    from drake_imitation.core.capture.rig_file import load_rig
    from drake_imitation.experiments.marker_sheet import write_marker_sheet

    check_output_file(args.output, args.overwrite, inputs=[args.rig])
    rig = load_rig(args.rig)
    pages = write_marker_sheet(rig, args.output)
    print(
        f"{args.output}: {len(rig.all_ids)} markers on {pages} A4 page(s); "
        "print at 100 % and check the 10 cm scale bar"
    )
    return 0


class _FrameProgress:
    """callable(stage, done, total): a tqdm bar on stderr (a line every
    10 % without tqdm or a terminal)."""

    def __init__(self):
        self.stage, self.bar, self.shown = None, None, -1

    def __call__(self, stage, done, total):
        if stage != self.stage:
            self.close()
            self.stage, self.shown = stage, -1
            if sys.stderr.isatty():
                try:
                    from tqdm import tqdm

                    self.bar = tqdm(
                        total=total, desc=stage, unit="frame", file=sys.stderr
                    )
                except ImportError:
                    self.bar = None
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
            return
        tenth = (10 * done) // max(total, 1)
        if tenth > self.shown:
            self.shown = tenth
            print(f"{stage}: {done}/{total} frames", file=sys.stderr)

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _segments(text):
    """An argparse type: START:END,START:END,... seconds."""
    out = []
    for part in text.split(","):
        try:
            a, b = (float(x) for x in part.split(":"))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected START:END seconds, got {part!r}"
            ) from None
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise argparse.ArgumentTypeError(
                f"segment {part!r}: END must be after START"
            )
        out.append((a, b))
    return out


def _check_arm(args):
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import (
        arm_joints,
        fixed_joint_positions,
    )
    from drake_imitation.station.reach import refuse_unreached, task_reach

    scenario = load_scenario(args.scenario)
    arm = scenario.imitator
    joints = arm_joints(arm, "imitator")
    print(
        f"imitator: {arm.file} ({len(joints)} joints), end effector "
        f"{arm.end_effector_frame}"
    )
    for name, low, high, velocity, effort in joints:
        print(
            f"  {name}: [{low:.4g}, {high:.4g}] rad, velocity "
            f"{velocity:.4g} rad/s, effort {effort:.4g} N m"
        )
    for name, position in fixed_joint_positions(arm, "imitator").items():
        print(f"  {name}: fixed at {position:.4g} (not commanded)")
    found = task_reach(scenario)
    for r in found:
        state = "reached" if r.reached else "NOT reached"
        print(
            f"  {r.label} at {[round(float(x), 3) for x in r.point]}: "
            f"{state} ({r.gap_m * 1000:.1f} mm)"
        )
    refuse_unreached(scenario, found)
    return 0


def _import_arm(args):
    from drake_imitation.station.arm_import import import_arm

    report = import_arm(
        args.model,
        args.out,
        overwrite=args.overwrite,
        srdf=args.srdf,
        derive_pairs=not args.no_derive,
        samples=args.samples,
        simplify=not args.no_simplify,
    )
    print(report.summary())
    return 0


def _sweep(args):
    from drake_imitation.experiments.sweep import run_sweep

    if args.dask is not None and args.workers is not None:
        raise ImitationError(
            "--workers is for local runs; a Dask cluster has its own workers"
        )
    try:
        summary = run_sweep(
            args.scenario,
            args.set or [],
            seeds=args.seeds,
            out_dir=args.out,
            workers=args.workers,
            dask=args.dask,
            retry_failed=args.retry_failed,
            progress=not args.quiet,
        )
    except KeyboardInterrupt as e:
        what = "terminated" if isinstance(e, Terminated) else "interrupted"
        print(
            f"drake-imitation sweep: {what}; finished trials are in "
            f"{args.out}/results.csv, run the same command to go on",
            file=sys.stderr,
        )
        return 143 if isinstance(e, Terminated) else 130
    print(
        f"{summary.total} trials: {summary.ran} run, {summary.skipped} "
        f"done before, {summary.failed} failed"
    )
    print(f"results: {summary.results}")
    return 1 if summary.failed else 0


def _learn(args):
    from drake_imitation.core.alignment import normalize_time
    from drake_imitation.core.io.demonstration_files import read_demonstrations
    from drake_imitation.core.learning import learn_task
    from drake_imitation.errors import DemonstrationError

    inputs = [*args.demos, *([args.bag_mapping] if args.bag_mapping else [])]
    check_output_file(args.output, args.overwrite, inputs=inputs)
    demos = [
        demo
        for path in args.demos
        for demo in read_demonstrations(path, args.bag_mapping)
    ]
    if args.resample is not None:
        demos = normalize_time(demos, args.resample)
    try:
        with progress.if_slow(f"learning from {len(demos)} demonstrations"):
            model = learn_task(
                demos,
                bandwidth=args.bandwidth,
                align=not args.no_align,
                estimator=args.estimator,
            )
    except DemonstrationError as e:
        if (
            args.no_align
            and args.resample is None
            and "one time axis" in str(e)
        ):
            raise DemonstrationError(
                f"{e}; with --no-align, pass --resample RATE_HZ"
            ) from None
        raise
    model.save(args.output)
    print(f"learned from {len(demos)} demonstrations -> {args.output}")
    print(describe(model))
    return 0


def _inspect(args):
    from drake_imitation.core.relations import TaskModel

    if args.plot:
        if not args.plot.lower().endswith(".png"):
            raise ImitationError(
                f"--plot {args.plot}: the plot is a PNG; name it .png"
            )
        check_output_file(args.plot, args.overwrite, inputs=[args.model])
    model = TaskModel.load(args.model)
    print(describe(model))
    if args.plot:
        from pathlib import Path

        from drake_imitation.experiments.plots import plot_relations

        with progress.if_slow(f"plotting {args.plot}"):
            plot_relations(model, args.plot, name=Path(args.model).name)
        print(f"plot: {args.plot}")
    return 0


def _calibrate(args):
    from drake_imitation.core.capture.calibration import (
        calibrate,
        image_paths,
        read_images,
    )
    from drake_imitation.core.capture.camera_file import save_camera

    if not args.output.lower().endswith((".yaml", ".yml")):
        raise ImitationError(
            f"-o {args.output}: the camera file is OpenCV FileStorage YAML; "
            f"name it .yaml or .yml"
        )
    paths = image_paths(args.images)
    check_output_file(args.output, args.overwrite, inputs=paths)
    result = calibrate(read_images(paths), args.board, fix_k3=not args.free_k3)
    camera = result.camera
    total = len(result.views) + len(result.skipped)
    print(f"board {args.board} found in {len(result.views)} of {total} images")
    for name, reason in result.skipped.items():
        print(f"  skipped {name}: {reason}")
    worst = int(result.view_errors_px.argmax())
    print(
        f"RMS reprojection error {camera.reprojection_error_px:.3f} px over "
        f"{camera.views} views (worst {result.views[worst].name}: "
        f"{result.view_errors_px[worst]:.3f} px)"
    )
    print(
        f"fx {camera.fx:.2f}  fy {camera.fy:.2f}  cx {camera.cx:.2f}  "
        f"cy {camera.cy:.2f} px ({camera.width}x{camera.height})"
    )
    coefficients = " ".join(f"{c:.4g}" for c in camera.distortion)
    print(
        f"distortion k1 k2 p1 p2 k3: {coefficients}"
        + ("" if args.free_k3 else " (k3 held at 0)")
    )
    if camera.reprojection_error_px > 1.0:
        print(
            "note: an RMS over 1 px usually means blurred images, a board "
            "that is not flat, or images taken at other zoom or focus "
            "settings; the views above the RMS are the ones to retake"
        )
    save_camera(args.output, camera)
    print(f"camera file: {args.output}")
    return 0


def _board_spec(text):
    """An argparse type: a ChArUco board spec."""
    from drake_imitation.core.capture.charuco import CharucoBoardSpec

    try:
        return CharucoBoardSpec.parse(text)
    except ImitationError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _bench(args):
    from drake_imitation.experiments.bench import run_benchmarks

    figures = run_benchmarks(
        repeats=args.repeats, log=None if args.json else progress.echo
    )
    if args.json:
        print(json.dumps(figures, indent=2))
    return 0


def _report(args):
    from drake_imitation.experiments.pages import regenerate

    print(f"page: {regenerate(args.out)}")
    return 0


def _experiments(args):
    from drake_imitation.experiments.report import (
        plan_experiments,
        run_experiments,
    )

    check_output_folder(args.out, args.overwrite)
    only = (
        None
        if args.only is None
        else [n.strip() for n in args.only.split(",") if n.strip()]
    )
    plan = plan_experiments(quick=args.quick, only=only)
    from drake_imitation.experiments.sweep.local import cores

    results = run_experiments(
        plan,
        args.out,
        overwrite=args.overwrite,
        log=progress.echo,
        workers=args.workers or cores(),
    )
    print(f"report: {args.out}/report.md ({results['wall_s']:.0f} s)")
    for name, error in results["errors"].items():
        print(f"{name}: error: {error}")
    return 1 if results["errors"] else 0


def _print_metrics(metrics, out):
    keys = (
        "success",
        "failure_reason",
        "planning_failure",
        "placement_error_m",
        "tilt_deg",
        "held_tilt_deg",
        "sponge_angle_deg",
        "orientation_error_deg",
        "grasps",
        "drops",
        "coverage",
        "obstacle_area_contact_fraction",
        "min_clearance_m",
        "marker_position_rmse_m",
        "joint_angle_rmse_rad",
        "planning_s",
        "plan_refined",
        "collision_checks_per_s",
        "incremental_success",
        "incremental_placement_error_m",
        "incremental_min_clearance_m",
        "num_demonstrations",
        "learning_s",
        "controller_update_us",
        "realtime_factor",
        "min_path_distance_to_demos_m",
    )
    for key in keys:
        if key in metrics:
            value = metrics[key]
            text = f"{value:.4g}" if isinstance(value, float) else value
            print(f"{key}: {text}")
    print(f"outputs: {out}")


def _live_meshcat():
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()
    print(f"Meshcat: {meshcat.web_url()}")
    return meshcat


def _serve(meshcat):
    print("Meshcat keeps serving the run; press Ctrl+C to quit.")
    try:
        import time

        while True:
            time.sleep(1.0)
    except KeyboardInterrupt as e:  # Ctrl+C ends the serving
        if isinstance(e, Terminated):
            raise


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors in the CLI's one-line form."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (--help for usage)\n")


def _count(text, low=1, high=10_000):
    """An argparse type: an integer in [low, high]."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an integer, got {text!r}"
        ) from None
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(
            f"must be in [{low}, {high}], got {value}"
        )
    return value


def _rate(text):
    """An argparse type: a rate in Hz, a finite number > 0 and <= 10 kHz."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number of Hz, got {text!r}"
        ) from None
    if not 0 < value <= 10_000:
        raise argparse.ArgumentTypeError(
            f"must be in (0, 10000] Hz, got {text}"
        )
    return value


def make_parser():
    parser = _Parser(
        prog="drake-imitation",
        description="Imitation learning with generalized task descriptions "
        "(Eppner et al., ICRA 2009) on Drake.",
    )
    debug = dict(
        action="store_true",
        help="on an error, also print the traceback (for developers)",
    )
    quiet = dict(
        action="store_true",
        help="do not say on stderr what a long command is doing",
    )
    verbose = dict(action="store_true", help="also show Drake's INFO log lines")
    common = _Parser(add_help=False)
    for flag, kwargs in (
        ("--debug", debug),
        ("--quiet", quiet),
        ("--verbose", verbose),
    ):
        parser.add_argument(flag, **kwargs)
        common.add_argument(flag, default=argparse.SUPPRESS, **kwargs)
    commands = parser.add_subparsers(
        dest="command", required=True, parser_class=_Parser
    )

    def add_command(name, **kwargs):
        return commands.add_parser(name, parents=[common], **kwargs)

    p = add_command(
        "simulate", help="demonstrate, learn, reproduce and measure a scenario"
    )
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--meshcat",
        action="store_true",
        help="show the reproduction live in Meshcat",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an output folder an earlier run wrote",
    )
    p.add_argument("--no-page", action="store_true", help=NO_PAGE)
    p.set_defaults(run=_simulate)

    p = add_command(
        "reproduce",
        help="reproduce a saved task model in a scenario's situation",
    )
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--model", required=True, help="task model .npz")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--meshcat",
        action="store_true",
        help="show the reproduction live in Meshcat",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an output folder an earlier run wrote",
    )
    p.add_argument("--no-page", action="store_true", help=NO_PAGE)
    p.set_defaults(run=_reproduce)

    p = add_command(
        "sweep",
        help="run a grid of simulations over "
        "scenario settings and seeds, in parallel",
    )
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=V1,V2,...",
        help="a scenario field (dotted: learning.bandwidth) and "
        "its values (YAML); repeat for a grid",
    )
    p.add_argument(
        "--seeds",
        type=_count,
        default=1,
        help="seeds per combination, added to demonstration.seed "
        "and capture.camera.seed (default 1: the scenario's own)",
    )
    p.add_argument(
        "--out", required=True, help="sweep folder: results.csv, trials/<id>/"
    )
    p.add_argument(
        "--workers",
        type=_count,
        help="local worker processes (default: the cores)",
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run on the Dask scheduler at ADDRESS (tcp://host:8786) instead",
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="run the trials recorded as failed again",
    )
    p.set_defaults(run=_sweep)

    p = add_command(
        "check-arm",
        help="report the imitator's joints and limits, and whether its end "
        "effector reaches every point of the task (exit 2 if not)",
    )
    p.add_argument("scenario", help="scenario YAML file")
    p.set_defaults(run=_check_arm)

    p = add_command(
        "import-arm",
        help="write a Drake-ready copy of a robot description (URDF or "
        "SDFormat): meshes converted to OBJ, the SRDF copied or derived",
    )
    p.add_argument("model", help="URDF (.urdf) or SDFormat (.sdf) file")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--srdf",
        help="the model's SRDF (default: one beside it or in ../srdf/, "
        "named after the file or the robot)",
    )
    p.add_argument(
        "--no-derive",
        action="store_true",
        help="without an SRDF, do not derive the collision pairs to disable",
    )
    p.add_argument(
        "--samples",
        type=_count,
        default=1000,
        help="random configurations checked to derive the pairs (default 1000)",
    )
    p.add_argument(
        "--no-simplify",
        action="store_true",
        help="convert every face of the visual meshes",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an output folder an earlier run wrote",
    )
    p.set_defaults(run=_import_arm)

    p = add_command(
        "learn",
        help="learn a task model from demonstrations",
        description="Learn a task model from demonstrations: our .npz "
        "files, CSV recordings (one demonstration each) and ROS 1 or ROS 2 "
        "bags (one per segment of --bag-mapping). See the README for the "
        "CSV columns and the mapping.",
    )
    p.add_argument(
        "demos",
        nargs="+",
        metavar="DEMO",
        help="a demonstration: .npz, .csv, a ROS 1 .bag, or a ROS 2 bag "
        "folder (or its .db3 / .mcap file)",
    )
    p.add_argument("-o", "--output", required=True, help="task model .npz")
    p.add_argument(
        "--bag-mapping",
        metavar="MAPPING.yaml",
        help="for bags: which TF frames or topics are the hand, the objects "
        "and the gripper, the rate and the segments",
    )
    p.add_argument(
        "--resample",
        type=_rate,
        metavar="RATE_HZ",
        help="before learning, resample every demonstration by uniform time "
        "scaling onto one time axis: RATE_HZ samples per second over the "
        "mean duration, each demonstration stretched or compressed to it "
        "(its first sample at 0 s, its last at the mean duration). With "
        "--no-align this is what makes demonstrations of different lengths "
        "learnable together",
    )
    p.add_argument(
        "--bandwidth",
        type=float,
        default=0.2,
        help="kernel window h, seconds (default 0.2)",
    )
    p.add_argument(
        "--estimator",
        default="local_quadratic",
        help="local_quadratic (default): a kernel-weighted parabola at each "
        "time, no lag and no curvature bias where demonstrations still move "
        "at their ends; local_linear: a line, no lag; parzen: the paper's "
        "Eq. 7-9",
    )
    p.add_argument(
        "--no-align",
        action="store_true",
        help="skip the DDTW alignment (the demonstrations must then share "
        "one time axis: see --resample)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing model file",
    )
    p.set_defaults(run=_learn)

    p = add_command(
        "capture",
        help="demonstrations from a video of a person wearing the markers",
        description="Track the marker rig in a video (or a folder of "
        "images) and write one demonstration per segment, plus "
        "capture.json. The camera must stand still; its pose comes from "
        "the rig's world markers on the table.",
    )
    p.add_argument(
        "video", help="video file (mp4, avi, ...) or a folder of images"
    )
    p.add_argument(
        "--camera", required=True, help="camera file (OpenCV or ROS YAML)"
    )
    p.add_argument("--rig", required=True, help="marker rig YAML")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument(
        "--segments",
        type=_segments,
        metavar="START:END,...",
        help="the demonstrations' spans in the video, seconds (default: "
        "cut where the hand rests)",
    )
    p.add_argument(
        "--whole",
        action="store_true",
        help="the whole video is one demonstration (no cut at pauses)",
    )
    p.add_argument(
        "--pause",
        type=float,
        default=0.8,
        help="a rest of the hand this long (s) separates demonstrations "
        "(default 0.8)",
    )
    p.add_argument(
        "--rate",
        type=_rate,
        default=5.0,
        help="samples per second of the demonstrations (default 5)",
    )
    p.add_argument(
        "--gripper",
        choices=("derived", "none"),
        default="derived",
        help="derived (default): grasp and release from the objects' "
        "motion; none: always open",
    )
    p.add_argument(
        "--grasps",
        metavar="CSV",
        help="annotation file of grasp and release times (header "
        "time_s,event) instead of --gripper",
    )
    p.add_argument(
        "--timestamps",
        metavar="CSV",
        help="frame times (header frame,time_s); default: "
        "VIDEO.timestamps.csv if it exists, else the video's frame rate",
    )
    p.add_argument(
        "--fps",
        type=_rate,
        help="frame rate of an image folder without timestamps",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an output folder an earlier run wrote",
    )
    p.set_defaults(run=_capture)

    p = add_command(
        "markers", help="print a rig's markers to scale on A4 pages (PDF)"
    )
    p.add_argument("--rig", required=True, help="marker rig YAML")
    p.add_argument("-o", "--output", required=True, help="PDF file")
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing PDF"
    )
    p.set_defaults(run=_markers)

    p = add_command("inspect", help="summarise a task model")
    p.add_argument("model", help="task model .npz")
    p.add_argument(
        "--plot",
        help="write the relations figure to this PNG (as a run's "
        "relations.png: every relation's sigma on a log scale and its mean "
        "+- sigma, the tight spans shaded)",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing plot file"
    )
    p.set_defaults(run=_inspect)

    p = add_command(
        "calibrate",
        help="calibrate a camera from images of a ChArUco board",
        description="Calibrate a camera from images of a ChArUco board "
        "(OpenCV): writes its intrinsics and lens distortion as an OpenCV "
        "FileStorage YAML camera file, which capture --camera reads.",
    )
    p.add_argument(
        "images",
        nargs="+",
        help="images of the board (files, or folders of .png/.jpg/... "
        "files), all from the camera at one resolution",
    )
    p.add_argument(
        "--board",
        required=True,
        type=_board_spec,
        help="the board: charuco:SXxSY:SQUARE_M:MARKER_M:DICTIONARY, e.g. "
        "charuco:5x7:0.04:0.03:DICT_5X5_100 (5 squares across, 7 down, "
        "squares 4 cm, markers 3 cm, OpenCV's DICT_5X5_100)",
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,
        help="camera file to write (.yaml)",
    )
    p.add_argument(
        "--free-k3",
        action="store_true",
        help="also fit the radial coefficient k3 (wide-angle lenses; by "
        "default it is held at 0, which keeps the principal point from "
        "overfitting on a few views)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing camera file",
    )
    p.set_defaults(run=_calibrate)

    p = add_command("bench", help="print performance figures")
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object instead of text",
    )
    p.add_argument(
        "--repeats",
        type=_count,
        default=5,
        help="runs per figure; medians are reported",
    )
    p.set_defaults(run=_bench)

    p = add_command(
        "experiments",
        help="run the paper's experiments and "
        "write report.md with measured tables and figures",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--quick",
        action="store_true",
        help="the study on 1..3 demonstrations x 1 seed, the leave-one-out "
        "on one set (CI: about 2 min on 2 cores)",
    )
    p.add_argument(
        "--only",
        help="comma-separated scenario names and/or 'convergence', "
        "'leave_one_out' (default: all)",
    )
    p.add_argument(
        "--workers",
        type=_count,
        help="worker processes running the jobs side by side (groups of "
        "scenarios, seeds of the study; default: the cores; 1: all in "
        "this process)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an output folder an earlier run wrote",
    )
    p.set_defaults(run=_experiments)

    p = add_command(
        "report",
        help="(re)write the self-contained HTML page of an output folder: "
        "index.html of a simulate or reproduce run, report.html of "
        "experiments",
    )
    p.add_argument(
        "out", metavar="OUT", help="an output folder drake-imitation wrote"
    )
    p.set_defaults(run=_report)
    return parser


def _exit_status(error):
    """(status, one-line message) of an exception that ended a command."""
    error = _signal_behind(error) or error
    if isinstance(error, Terminated):
        return 143, "terminated (SIGTERM); nothing of the run was kept"
    if isinstance(error, KeyboardInterrupt):
        return 130, "interrupted; nothing of the run was kept"
    if isinstance(error, PlanningError):  # the task failed: no plan found
        return 1, str(error)
    if isinstance(error, ImitationError):
        return 2, f"error: {error}"
    if isinstance(error, OSError):
        where = f"{error.filename}: " if error.filename else ""
        return 2, f"error: {where}{error.strerror or error}"
    if isinstance(error, MemoryError):
        return 2, (
            "error: out of memory (an input asks for more than this "
            "machine has)"
        )
    text = " ".join(str(error).split())
    return 1, (
        f"internal error: {type(error).__name__}: {text} (a bug; "
        f"--debug shows the traceback)"
    )


def _signal_behind(error):
    """The KeyboardInterrupt or Terminated behind an exception, or None: a
    signal that arrives while an extension module initialises ends as that
    module's ImportError ('initialization failed', pybind11), raised from
    the signal's exception."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, (KeyboardInterrupt, Terminated)):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None


def _raise_terminated(signum, frame):
    raise Terminated()


def main(argv=None):
    """Runs one command; returns the exit status (see the module doc).

    Every exception ends in one line on stderr: 2 for bad input, 1 for a
    run that ran and failed (or a bug), 130 for SIGINT and 143 for SIGTERM,
    which goes through the same clean-up as Ctrl+C. `--debug` also prints
    the traceback.
    """
    args = make_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        with (
            progress.drake_info(args.verbose),
            progress.reporting(enabled=not args.quiet),
        ):
            return args.run(args)
    except BaseException as e:  # noqa: BLE001 - the CLI's error boundary
        if isinstance(e, SystemExit):
            raise
        status, message = _exit_status(e)
        if args.debug:
            traceback.print_exc()
        print(f"drake-imitation {args.command}: {message}", file=sys.stderr)
        return status
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["describe", "main", "make_parser"]
