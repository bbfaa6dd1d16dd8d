"""Robot grasp trials in PyBullet: Jiang 2011 §VII-B's protocol on a simulated Panda, and its command line.

A trial: render the frame with the eye-to-hand camera → a detector from the registry → its ranked candidates →
the 7-D gripper pose of each in the robot frame through the camera's *believed* extrinsics (the detector's own
pose when it gives one, else :func:`grasplib.camera.rectangle_to_pose` of its rectangle) → the finger-clearance
check on the depth map (:mod:`grasplib.clearance`; it sets the opening and how deep to go, and passes over
candidates that leave the open hand no room) → IK (Zhang 2019 §3.4, :mod:`grasplib.sim.ik`) → move to the
pregrasp, 10 cm back along the approach → straight approach → close → lift 20 cm → hold 30 simulated seconds. As
Jiang's Table II (footnote 3) a trial records three stages:

* **prediction correct** — the rectangle metric (:func:`grasplib.metrics.rectangle_metric`) of the executed
  rectangle (the detector's best, or the first clear one after it) against the scene's labels;
* **reaching success** — the arm reaches the grasp pose without hitting the object first: no contact with a
  normal force above ``contact_force`` on the way to the pregrasp, and on the straight approach none that stops
  the hand farther than ``reach_position_tol`` from the grasp pose (the approach is a guarded move,
  ``stop_on_contact``; :class:`~grasplib.sim.trial_config.RobotTrialConfig`);
* **grasp-and-hold success** — the object is lifted and still held after the hold.

and the reason of any failure (:data:`~grasplib.sim.trial_config.FAILURES`); a trial never raises for a physical
outcome. A trial builds its own fresh ``p.DIRECT`` world, so the same seed gives the same outcome.

The pieces, one module each: :mod:`~grasplib.sim.trial_config` (configuration, outcome),
:mod:`~grasplib.sim.primitives` (the harness's objects and geometric labels), :mod:`~grasplib.sim.trial_specs`
(the other scenes, the seed rule), :mod:`~grasplib.sim.trial_scene` (the built scene),
:mod:`~grasplib.sim.grasp_pose` (candidate → TCP pose, clearance), :mod:`~grasplib.sim.motion` (stepping and
moving), :mod:`~grasplib.sim.execution` (one trial on a built scene), :mod:`~grasplib.sim.three_finger_trial` (the
same with the three-finger hand on the flange, for a detector whose class has ``hand = "three-finger"``: its
contact triples instead of rectangles), :mod:`~grasplib.sim.clearing` (table
clearing), :mod:`~grasplib.sim.trial_sets` (the experiments' scene lists) and :mod:`~grasplib.sim.trial_reports`
(rates, tables, snapshots). The free-floating gripper trials that label the dataset are
:mod:`grasplib.sim.labelling`'s, not these.

Command line: ``python -m grasplib trials --method NAME --objects primitives --trials N --seed S`` prints one JSON
object (sorted keys): the rate of each stage, per-object rows and failure reasons.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .. import metrics, paths
from ..detectors import create, names
from . import drop_labels
from . import ik as ikmod
from .clearing import clear_table, clearing_spec
from .execution import detector_hand, trial_on
from .primitives import PRIMITIVES, Primitive, TableSpec, primitive
from .trial_config import RobotTrialConfig, Setup, TrialOutcome
from .trial_reports import summarise
from .trial_scene import Scene
from .trial_sets import (
    LE2010_OBJECTS,
    clutter_specs,
    le2010_object_specs,
    novel_object_specs,
    rack_specs,
    single_object_specs,
)
from .trial_specs import TRIALS_PER_GROUP, CatalogueScene, DatasetScene, RackScene, trial_seed


def run_robot_trial(spec: TableSpec | CatalogueScene | DatasetScene | RackScene, method: str,
                    setup: Setup | None = None, detector=None,
                    observer: Callable[[Scene, str, float], None] | None = None) -> TrialOutcome:
    """One complete robot trial on a fresh scene: image → ``method``'s candidates → robot → outcome.

    ``setup`` defaults to :class:`~grasplib.sim.trial_config.Setup`, with the hand the detector's candidates are
    for on the robot (:func:`~grasplib.sim.execution.detector_hand`: a ``"three-finger"`` detector's triples go to
    the three-finger hand); ``detector`` an already created (and fitted) detector, else ``create(method)``;
    ``observer(scene, stage, t)`` is called during the motion (e.g. a meshcat recorder).
    """
    setup = (Setup() if setup is None else setup).with_hand(detector_hand(method, detector))
    scene = Scene.build(spec, setup)
    kin = ikmod.Kinematics(setup.robot)
    try:
        return trial_on(scene, method, setup, detector, kin, observer)[0]
    finally:
        kin.close()
        scene.close()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--method", required=True, help="a registered detector name")
    parser.add_argument("--model", metavar="FILE", help="a trained model saved by `evaluate --save-model` (for the "
                                                        "learnt methods; its method must be --method)")
    parser.add_argument("--objects", default="primitives",
                        help="the objects of the single-object trials: 'test' (the catalogue's novel objects, "
                             "--trials per category), 'le2010' (Le 2010 Table III's eight kinds, --trials each), "
                             "'primitives' (all 12), 'graspable' (the 10 narrower than the gripper) or "
                             "comma-separated primitive names")
    parser.add_argument("--trials", type=int, default=10, help="trials per object (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="experiment seed (default 0)")
    parser.add_argument("--clear", type=int, default=0, metavar="N",
                        help="instead: table clearing of N objects, --trials scenes")
    parser.add_argument("--clutter", type=int, default=0, metavar="N",
                        help="instead: one grasp on each of --trials piles of N novel objects")
    parser.add_argument("--rack", action="store_true",
                        help="instead: one grasp on each of --trials dish racks (Saxena 2008 Table 3)")
    parser.add_argument("--ik", default="jacobian", choices=["jacobian", "builtin"], help="IK solver")
    parser.add_argument("--calibration-error", type=float, default=0.0, help="camera calibration error (m)")
    parser.add_argument("--hold", type=float, default=30.0, help="hold time in simulated seconds (default 30)")
    parser.add_argument("--open", dest="open_to", default="max", choices=["max", "rectangle"],
                        help="open the fingers fully (default) or to the rectangle's width before the approach")
    parser.add_argument("--no-clearance", dest="clearance", action="store_false",
                        help="execute the detector's best rectangle as it is, without the finger-clearance check "
                             "on the depth map (opening, depth, and the next rectangle when blocked)")
    parser.add_argument("--rows", action="store_true", help="also print every trial's outcome")
    parser.add_argument("--labelled-only", action="store_true",
                        help="with --objects test: only the dataset's own labelled scenes (no fresh drops)")


@contextlib.contextmanager
def native_stdout_to_stderr():
    """Send what C code prints on file descriptor 1 (PyBullet prints ``argv[0]=`` on every connect) to stderr
    for the duration, so that the command's stdout holds only its JSON."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def run(args: argparse.Namespace) -> int:
    from ..cli import UserError

    if args.method not in names():
        raise UserError(f"unknown method {args.method!r}; registered: {', '.join(names())}")
    if not 1 <= args.trials <= TRIALS_PER_GROUP:
        raise UserError(f"--trials must be between 1 and {TRIALS_PER_GROUP}, got {args.trials}")
    detector = None
    if args.model:
        from ..detect import load_detector

        detector = load_detector(args.model)
        if detector.name != args.method:
            raise UserError(f"{args.model} holds a {detector.name!r} model, not {args.method!r}")
    elif getattr(create(args.method), "fitted", True) is False:
        raise UserError(f"method {args.method!r} must be trained first: pass --model FILE "
                        "(made by `python -m grasplib evaluate --save-model FILE`)")
    args.detector = detector
    setup = Setup(trial=replace(RobotTrialConfig(), ik_method=args.ik, calibration_error=args.calibration_error,
                                hold=args.hold, open_to=args.open_to, clearance=args.clearance))
    objects: tuple[Primitive, ...] = ()
    if sum(map(bool, (args.clutter, args.clear, args.rack))) > 1:
        raise UserError("--clutter, --clear and --rack are different experiments: give one")
    if args.rack:
        args.objects = "rack"
    elif args.clutter:
        args.objects = "clutter"
    elif args.objects == "test":
        if args.method == "oracle" and not args.labelled_only:
            missing = drop_labels.unlabelled(novel_object_specs(args.trials, args.seed))
            if missing:
                raise UserError(f"the oracle needs labelled scenes, and {len(missing)} drops have no physics labels "
                                f"(first: {paths.relative(drop_labels.path(missing[0]))}): `python -m grasplib "
                                "experiments` makes those of the committed trials (--trials 10 --seed 0); or add "
                                "--labelled-only (dataset scenes only)")
        if args.clear:
            raise UserError("--clear runs on primitive scenes (use --objects primitives)")
    elif args.objects == "le2010":
        if args.clear:
            raise UserError("--clear runs on primitive scenes (use --objects primitives)")
    elif args.objects == "primitives":
        objects = PRIMITIVES
    elif args.objects == "graspable":
        objects = PRIMITIVES[:-2]
    else:
        try:
            objects = tuple(primitive(n.strip()) for n in args.objects.split(","))
        except KeyError as e:
            raise UserError(f"--objects {args.objects!r}: {e.args[0]}") from None
    report: dict = {"method": args.method, "model": paths.relative(args.model) if args.model else None,
                    "objects": args.objects, "seed": args.seed, "ik": args.ik,
                    "calibration_error": args.calibration_error, "hold_s": args.hold, "open_to": args.open_to,
                    "clearance": args.clearance,
                    "protocol": "Jiang 2011 §VII-B: pregrasp 0.10 m, straight approach, close, lift 0.20 m, hold; "
                                + ("novel objects: dataset test scenes with physics labels, then fresh drops, "
                                   "physics-labelled in the trial camera's frame where data/trials/drop_labels holds "
                                   "their record" if args.objects == "test"
                                   else "Le 2010 Table III's kinds: fresh drops of one novel catalogue object each "
                                   "(no physics labels) and a ball primitive (geometric labels)"
                                   if args.objects == "le2010"
                                   else "Saxena 2008 Table 3's dishwasher: one grasp on each dish rack (two plates "
                                   "and a bowl on edge between tines, a mug upside down; novel catalogue objects, no "
                                   "physics labels)" if args.rack
                                   else f"Saxena 2008 Table 2's clutter: one grasp on each pile of {args.clutter} "
                                   "novel catalogue objects dropped together (no physics labels); success: any "
                                   "object held" if args.clutter
                                   else "labels: geometric antipodal rectangles of the primitives")}
    with native_stdout_to_stderr():
        _experiment(args, setup, objects, report)
    json.dump(report, sys.stdout, sort_keys=True)
    sys.stdout.write("\n")
    return 0


def _experiment(args: argparse.Namespace, setup: Setup, objects: tuple[Primitive, ...], report: dict) -> None:
    """Run the trials or clearing scenes the arguments ask for; fill ``report``."""
    if args.clear:
        outs = []
        for k in range(args.trials):
            outs.append(clear_table(clearing_spec(args.clear, trial_seed(args.seed, k)), args.method, setup,
                                    detector=args.detector))
        report["clearing"] = {
            "n_objects": args.clear, "scenes": len(outs),
            "grasp_success": round(metrics.rate([a.held for o in outs for a in o.attempts]), 4),
            "percent_cleared": round(float(np.mean([o.percent_cleared for o in outs])), 2),
            "attempts": sum(len(o.attempts) for o in outs),
            "failures": dict(sorted(Counter(a.failure for o in outs for a in o.attempts if a.failure).items())),
            "per_scene": [{"objects": [q.name for q in clearing_spec(args.clear, trial_seed(args.seed, k)).objects],
                           "cleared": o.cleared, "attempts": len(o.attempts)} for k, o in enumerate(outs)],
        }
        if args.rows:
            report["rows"] = [[a.to_dict() for a in o.attempts] for o in outs]
    else:
        if args.rack:
            specs = rack_specs(args.trials, args.seed, setup)
        elif args.clutter:
            specs = clutter_specs(args.clutter, args.trials, args.seed)
            report["clutter_objects"] = args.clutter
        elif args.objects == "le2010":
            specs = le2010_object_specs(args.trials, args.seed)
            report["kinds"] = dict(LE2010_OBJECTS)
        elif args.objects == "test":
            specs = novel_object_specs(args.trials, args.seed)
            if args.labelled_only:
                specs = [q for q in specs if isinstance(q, DatasetScene)]
            report["labelled_dataset_scenes"] = sum(isinstance(q, DatasetScene) for q in specs)
            report["dataset_scenes"] = sorted(q.name for q in specs if isinstance(q, DatasetScene))
            report["catalogue_drops"] = len(drop_labels.drops(specs))
            report["labelled_drops"] = report["catalogue_drops"] - len(drop_labels.unlabelled(specs))
        else:
            specs = single_object_specs(objects, args.trials, args.seed)
        outs, skipped = [], Counter()
        for spec in specs:
            try:
                outs.append(run_robot_trial(spec, args.method, setup, detector=args.detector))
            except FileNotFoundError as e:  # a dataset scene removed while the experiment ran (a rebuild)
                print(f"skipped: {e}", file=sys.stderr)
                skipped["dataset scene missing"] += 1
        report["skipped"] = dict(sorted(skipped.items()))
        report.update(summarise(outs))
        if args.rows:
            report["rows"] = [o.to_dict() for o in outs]
