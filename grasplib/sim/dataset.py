"""``python -m grasplib dataset …``: build, export and check the physics-labelled simulated dataset.

``build`` samples and settles scenes, renders them, samples candidate rectangles and labels every one by gripper
trials (:mod:`grasplib.sim.labelling`), confirms every provisional Good grade with more tries
(:func:`confirm_scene`), and writes one gzipped JSON file per scene under ``OUT/scenes/`` — the scene
definition (settled poses, camera, lighting, background) and every candidate with its trial outcomes and grade.
That is the compact, expensive part, committed under ``data/sim/``. A build is resumable: each scene file is
written atomically when its scene is done, and a restarted build skips the files that exist, so a killed build
ends with exactly the same files (same seed → byte-identical files; gzip without a timestamp). It runs on local
processes (``--workers``) or on a Dask ``distributed`` cluster (``--scheduler ADDR``); the workers return the file
bytes and the client writes them.

``export`` (or :func:`ensure_exported`, on first use) regenerates the images deterministically from the scene
files and writes them in Cornell layout with
:func:`grasplib.datasets.cornell.write_frame` (positives: grade ≥ 1; negatives: candidates that never succeeded),
plus side files ``NN/pcdNNNNsim.npz`` (ideal depth, object ids, background depth) and ``NN/pcdNNNNsim.json``
(grades, every candidate's outcomes, camera, object poses). ``check`` re-executes stored positives and negatives
under fresh perturbations (the label quality check of the notebook).
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
import os
import shutil
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from .. import paths
from .. import rectangles as rect
from ..candidates import CandidateConfig, sample_candidates
from ..files import atomic_write, remove_unfinished
from . import local_jobs

DEFAULT_OUT = paths.DATA / "sim"
EXPORT_ROOT = paths.DATA / "cache" / "sim_cornell"
FORMAT = 4  # 2: negatives rest on max_tries failures; 3: near-miss candidates; 4: Good grades confirmed
# of the Cornell-layout export; 2: d.tiff tagged with its depth kind ("z"); 3: backgrounds keep their depth
EXPORT_FORMAT = 3
UPGRADABLE = {3}  # older record formats the build brings up to date (by confirming their Goods), not relabels


@dataclass(frozen=True)
class BuildPlan:
    """What a build makes: ``single`` single-object scenes and ``clutter`` scenes of 2–8 objects from ``seed``;
    candidate counts per object; ``rounds`` of extra candidates when an image lacks ``min_positives`` Good or
    ``min_negatives`` never-succeeding rectangles; ``clutter_test_share`` of clutter scenes made of test objects.
    The default sizes leave a margin above the 320 single / 80 clutter images wanted, for scenes below the label
    quota.
    Rounds after the first sample only what is missing (antipodal pairs for positives, random for negatives)."""

    seed: int = 3
    single: int = 460
    clutter: int = 85
    antipodal: int = 8
    random: int = 4
    near: int = 4
    clutter_antipodal: int = 4
    clutter_random: int = 2
    clutter_near: int = 1
    rounds: int = 3
    min_positives: int = 3
    min_negatives: int = 5
    clutter_test_share: float = 0.3
    format: int = FORMAT

    def compatible(self, other: BuildPlan) -> bool:
        """Two plans produce the same files for the scenes they share (sizes may differ; a plan of an
        :data:`UPGRADABLE` format is compatible with the current one, its records are upgraded in place)."""
        a, b = (replace(x, single=0, clutter=0, format=FORMAT if x.format in UPGRADABLE else x.format)
                for x in (self, other))
        return a == b


def _scene_seed(seed: int, kind: str, index: int, attempt: int) -> int:
    return int(np.random.SeedSequence([seed, 0 if kind == "single" else 1, index, attempt]).generate_state(1)[0])


def scene_name(kind: str, index: int) -> str:
    return f"{kind}_{index:04d}"


def scene_objects(plan: BuildPlan, kind: str, index: int, catalogue) -> list[str]:
    """The catalogue ids in a scene: single scenes walk a seeded permutation of the catalogue (every object
    appears about equally often); a clutter scene draws 2–8 distinct objects of one split."""
    ids = [s.id for s in catalogue]
    if kind == "single":
        perm = np.random.default_rng([plan.seed, 7]).permutation(len(ids))
        return [ids[perm[index % len(ids)]]]
    rng = np.random.default_rng([plan.seed, 11, index])
    split = "test" if rng.random() < plan.clutter_test_share else "train"
    pool = [s.id for s in catalogue if s.split == split]
    n = int(rng.integers(2, 9))
    return sorted(rng.choice(pool, size=min(n, len(pool)), replace=False).tolist())


def label_scene(plan: BuildPlan, kind: str, index: int) -> dict:
    """Sample, settle, render and label one scene, then confirm its Good grades (:func:`confirm_scene`); returns
    its JSON-able record (deterministic in the plan)."""
    return confirm_scene(_label_provisional(plan, kind, index))


def quota(candidates: list[dict], plan: BuildPlan, max_tries: int) -> tuple[int, int, bool]:
    """``(positives, negatives, meets the plan's quota)`` of labelled candidates: positives of grade ≥ 1, negatives
    that failed every one of ``max_tries`` tries."""
    pos = sum(c["grade"] >= 1 for c in candidates)
    neg = sum(c["rate"] == 0 and len(c["outcomes"]) >= max_tries for c in candidates)
    return pos, neg, bool(pos >= plan.min_positives and neg >= plan.min_negatives)


def confirm_scene(record: dict, plan: BuildPlan | None = None) -> dict:
    """Confirm every provisional Good of a scene record (:meth:`grasplib.sim.labelling.Labeller.confirm`) in a
    freshly rendered world, so that a fresh build and the upgrade of a format-3 record take the same path and give
    the same bytes; recounts positives, negatives and the quota. Returns the record at :data:`FORMAT`."""
    from . import labelling as lab
    from . import objects as objs
    from . import scene as sc

    plan = plan or BuildPlan()
    out = dict(record, candidates=list(record["candidates"]))
    todo = [i for i, c in enumerate(out["candidates"]) if lab.needs_confirmation(c)]
    spec = sc.SceneSpec.from_dict(record["scene"])
    confirmed = 0
    if todo:
        frame, world, bodies = sc.render_frame(spec, objs.load_catalogue())
        try:
            labeller = lab.Labeller(world, bodies, frame.meta["camera"], frame.meta["ideal_depth"])
            for i in todo:
                out["candidates"][i] = labeller.confirm(out["candidates"][i], spec.noise_seed, i)
            confirmed = labeller.trials_run
        finally:
            world.close()
    pos, neg, ok = quota(out["candidates"], plan, lab.GripperTrialConfig().max_tries)
    out.update(format=FORMAT, trials=record["trials"] + confirmed, positives=pos, negatives=neg, meets_quota=ok,
               confirmation_trials=confirmed, config=lab.config_dict())
    return out


def _label_provisional(plan: BuildPlan, kind: str, index: int) -> dict:
    """The first labelling pass of :func:`label_scene`: Good grades still provisional."""
    from . import labelling as lab
    from . import objects as objs
    from . import scene as sc

    catalogue = objs.load_catalogue()
    specs = objs.by_id(catalogue)
    ids = scene_objects(plan, kind, index, catalogue)
    name = scene_name(kind, index)
    failures = []
    for attempt in range(20):
        seed = _scene_seed(plan.seed, kind, index, attempt)
        try:
            spec = sc.sample_scene(name, kind, seed, ids, catalogue)
            break
        except RuntimeError as e:
            failures.append(str(e))
    else:
        raise RuntimeError(f"scene {name}: 20 drops failed; last: {failures[-1]}")
    spec.meta["drop_failures"] = len(failures)
    frame, world, bodies = sc.render_frame(spec, catalogue)
    try:
        labeller = lab.Labeller(world, bodies, frame.meta["camera"], frame.meta["ideal_depth"])
        candidates, rounds = label_candidates(labeller, frame, spec.noise_seed, plan, kind)
        visible = [int((frame.object_ids == i + 1).sum()) for i in range(len(bodies))]
    finally:
        world.close()
    pos, neg, ok = quota(candidates, plan, labeller.trial.max_tries)
    return {"format": 3, "name": name, "kind": kind, "index": index,
            "split": sorted({specs[i].split for i in ids})[0],
            "objects": [{"id": i, "name": specs[i].name, "category": specs[i].category, "pixels": v}
                        for i, v in zip([o["id"] for o in spec.objects], visible, strict=True)],
            "scene": spec.to_dict(), "candidates": candidates, "rounds": rounds,
            "trials": labeller.trials_run, "positives": pos, "negatives": neg, "meets_quota": ok,
            "config": lab.config_dict()}


def label_candidates(labeller, frame, seed: int, plan: BuildPlan, kind: str = "single") -> tuple[list[dict], int]:
    """Sample candidates on ``frame`` (its ``meta["ideal_depth"]``, ``object_ids`` and ``K``) and label each with
    ``labeller``, in up to ``plan.rounds`` rounds until the scene meets the quota; Good grades stay provisional.
    Returns the candidates (each with its ``round``) and the rounds run. Candidate draws come from
    ``default_rng([seed, 101, round])`` and trial perturbations from ``seed``."""

    per = ((plan.antipodal, plan.random, plan.near) if kind == "single"
           else (plan.clutter_antipodal, plan.clutter_random, plan.clutter_near))
    candidates: list[dict] = []
    rounds = pos = neg = 0
    while rounds < plan.rounds:
        rng = np.random.default_rng([seed, 101, rounds])
        # later rounds sample only what is missing: antipodal pairs for positives, random rectangles and near misses
        # for negatives
        a, r, m = per
        if rounds > 0:
            a = a if pos < plan.min_positives else 0
            r, m = (r, m) if neg < plan.min_negatives else (0, 0)
        cconf = CandidateConfig(antipodal_per_object=a, random_per_object=r, near_per_object=m)
        new = sample_candidates(frame.meta["ideal_depth"], frame.object_ids, frame.K, rng, cconf)
        rounds += 1
        for c in new:
            c["round"] = rounds - 1
            candidates.append(labeller.label(c, seed, len(candidates)))
        pos, neg, ok = quota(candidates, plan, labeller.trial.max_tries)
        if ok or not new:
            break
    return candidates, rounds


def encode(record: dict) -> bytes:
    """Gzipped JSON with sorted keys and no timestamp: the same record gives the same bytes."""
    raw = json.dumps(record, sort_keys=True, separators=(",", ":")).encode()
    return gzip.compress(raw, compresslevel=9, mtime=0)


def decode(path: Path) -> dict:
    try:
        return json.loads(gzip.decompress(Path(path).read_bytes()))
    except (OSError, ValueError) as e:
        raise ValueError(f"{paths.relative(path)}: not a readable scene file ({e})") from e


def _task(plan_dict: dict, kind: str, index: int, previous: dict | None = None) -> tuple[str, bytes]:
    """One scene's file bytes: labelled from scratch, or ``previous`` (a record of an :data:`UPGRADABLE` format)
    brought up to date."""
    plan = BuildPlan(**plan_dict)
    record = label_scene(plan, kind, index) if previous is None else confirm_scene(previous, plan)
    return scene_name(kind, index), encode(record)


def jobs(plan: BuildPlan) -> list[tuple[str, int]]:
    """The scenes of a plan in build order: clutter scenes interleaved evenly among the single ones, so that a
    build stopped early holds both kinds in proportion (the files do not depend on the order)."""
    single = [("single", i) for i in range(plan.single)]
    clutter = [("clutter", i) for i in range(plan.clutter)]
    keyed = [((i + 0.5) / max(plan.single, 1), 0, j) for i, j in enumerate(single)]
    keyed += [((i + 0.5) / max(plan.clutter, 1), 1, j) for i, j in enumerate(clutter)]
    return [j for *_, j in sorted(keyed)]


def build(plan: BuildPlan, out: Path = DEFAULT_OUT, workers: int = 1, scheduler: str | None = None,
          progress: bool = True) -> dict:
    """Build or extend the dataset under ``out`` (see the module docstring). Returns counts."""
    from tqdm import tqdm

    from ..cli import UserError

    out = Path(out)
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    plan_file = out / "plan.json"
    if plan_file.is_file():
        old = BuildPlan(**json.loads(plan_file.read_text()))
        if not old.compatible(plan):
            raise UserError(f"{paths.relative(plan_file)} was built with {old}; this build asks for {plan}: "
                            "use another --out or the same parameters")
    atomic_write(plan_file, (json.dumps(asdict(plan), sort_keys=True, indent=1) + "\n").encode())
    remove_unfinished(out / "scenes")  # a killed build's unfinished writes
    todo = []  # (kind, index, previous record to upgrade or None)
    for k, i in jobs(plan):
        f = out / "scenes" / f"{scene_name(k, i)}.json.gz"
        if not f.is_file():
            todo.append((k, i, None))
            continue
        record = decode(f)
        fmt = record.get("format")
        if fmt in UPGRADABLE:
            todo.append((k, i, record))
        elif fmt != FORMAT:
            raise UserError(f"{paths.relative(f)} is of record format {fmt}, which this build ({FORMAT}) cannot "
                            "upgrade: build into another --out")
    done = len(jobs(plan)) - len(todo)
    bar = tqdm(total=len(jobs(plan)), initial=done, disable=not progress, unit="scene", desc="labelling")
    pd = asdict(plan)
    written = 0
    try:
        if scheduler:
            from distributed import Client
            from distributed import as_completed as dask_completed

            with Client(scheduler) as client:
                futures = [client.submit(_task, pd, k, i, prev, pure=False,
                                         key=f"grasplib-{scene_name(k, i)}-{plan.seed}") for k, i, prev in todo]
                for fut in dask_completed(futures):
                    name, data = fut.result()
                    atomic_write(out / "scenes" / f"{name}.json.gz", data)
                    written += 1
                    bar.update()
        else:
            for name, data in local_jobs.results(_task, [(pd, k, i, prev) for k, i, prev in todo], workers):
                atomic_write(out / "scenes" / f"{name}.json.gz", data)
                written += 1
                bar.update()
    finally:
        bar.close()
    return {"scenes": len(jobs(plan)), "written": written, "already_done": done}


def load_records(root: Path = DEFAULT_OUT, kind: str | None = None) -> list[dict]:
    """Every scene record under ``root/scenes`` (sorted by name), optionally only one ``kind``."""
    files = sorted((Path(root) / "scenes").glob("*.json.gz"))
    recs = [decode(f) for f in files]
    return [r for r in recs if kind is None or r["kind"] == kind]


def positives_negatives(record: dict) -> tuple[list[dict], list[dict]]:
    """The record's Cornell positives (grade ≥ 1) and negatives (failed every one of ``max_tries`` tries)."""
    pos = [c for c in record["candidates"] if c["grade"] >= 1]
    tries = record["config"]["trial"]["max_tries"]
    neg = [c for c in record["candidates"] if c["rate"] == 0 and len(c["outcomes"]) >= tries]
    return pos, neg


@dataclass(frozen=True)
class RecordLabels:
    """A labelled record's labels as a :class:`~grasplib.frame.Frame` holds them: ``positives`` ``(P, 4, 2)`` and
    ``negatives`` ``(N, 4, 2)`` corners (pixels, the convention of :mod:`grasplib.rectangles`), ``grades`` ``(P,)``
    int64 per positive (Le 2010: 1 Good, 2 Very Good)."""

    positives: np.ndarray
    negatives: np.ndarray
    grades: np.ndarray


def record_labels(record: dict) -> RecordLabels:
    """The labels of a physics-labelled record (a dataset scene or a trial drop: both hold ``candidates`` and
    ``config``), from :func:`positives_negatives`: the one place where candidates become rectangles."""
    pos, neg = positives_negatives(record)
    return RecordLabels(
        positives=rect.centre_to_corners(np.array([c["rect"] for c in pos], float).reshape(-1, 5)),
        negatives=rect.centre_to_corners(np.array([c["rect"] for c in neg], float).reshape(-1, 5)),
        grades=np.array([c["grade"] for c in pos], dtype=np.int64))


def record_frame(record: dict):
    """Re-render a record's scene (deterministic) → :class:`~grasplib.frame.Frame` with its labels: positives,
    negatives (corners), ``grades`` per positive, and ``meta["candidates"]`` (every tried candidate)."""
    from . import objects as objs
    from . import scene as sc

    catalogue = objs.load_catalogue()
    frame, world, _ = sc.render_frame(sc.SceneSpec.from_dict(record["scene"]), catalogue)
    world.close()
    labels = record_labels(record)
    frame.positives, frame.negatives, frame.grades = labels.positives, labels.negatives, labels.grades
    frame.meta.update(candidates=record["candidates"], split=record["split"], kind=record["kind"],
                      object_name="+".join(o["name"] for o in record["objects"]))
    return frame


def export_scenes(names: list[str], folder: Path, root: Path = DEFAULT_OUT) -> Path:
    """A Cornell-layout export of just the scenes ``names`` of the dataset under ``root``, made in ``folder`` (their
    records copied to ``folder/scenes``, exported to ``folder/cornell`` without point clouds, every record whatever
    its label quota); returns the export's root, for :func:`grasplib.evaluate.sim_frames`."""
    import shutil

    (Path(folder) / "scenes").mkdir(parents=True, exist_ok=True)
    for name in names:
        shutil.copy(Path(root) / "scenes" / f"{name}.json.gz", Path(folder) / "scenes")
    out = Path(folder) / "cornell"
    export(Path(folder), out, progress=False, point_cloud=False)
    return out


def export(root: Path = DEFAULT_OUT, out: Path = EXPORT_ROOT, kind: str | None = None, progress: bool = True,
           point_cloud: bool = True, require_quota: bool = True) -> dict:
    """Export every record that meets its label quota (all records if not ``require_quota``) in Cornell layout
    under ``out``; image ids in record order (single scenes first, then clutter). Returns counts, with the
    skipped scenes listed."""
    from tqdm import tqdm

    from ..datasets import cornell

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    records = load_records(root, kind)
    records.sort(key=lambda r: (r["kind"] != "single", r["index"]))
    rows, skipped = [], []
    image_id = 0
    for rec in tqdm(records, disable=not progress, unit="image", desc="export"):
        if require_quota and not rec["meets_quota"]:
            skipped.append(rec["name"])
            continue
        frame = record_frame(rec)
        bg = f"pcdb_{image_id:04d}"
        frame.meta["background"] = bg
        written = cornell.write_frame(out, frame, image_id, point_cloud=point_cloud)
        stem = written["rgb"].with_name(written["rgb"].name[: -len("r.png")])
        buf = io.BytesIO()
        np.savez_compressed(buf, ideal_depth=frame.meta["ideal_depth"], object_ids=frame.object_ids,
                            background_depth=frame.background.depth,
                            background_ideal_depth=frame.background.meta["ideal_depth"])
        atomic_write(Path(f"{stem}sim.npz"), buf.getvalue())
        side = {"name": rec["name"], "kind": rec["kind"], "split": rec["split"], "objects": rec["objects"],
                "grades": frame.grades.tolist(), "candidates": rec["candidates"],
                "camera": rec["scene"]["camera"], "poses": rec["scene"]["objects"]}
        atomic_write(Path(f"{stem}sim.json"), (json.dumps(side, sort_keys=True) + "\n").encode())
        name = "+".join(o["name"] for o in rec["objects"])
        rows.append((image_id, rec["objects"][0]["id"] if rec["kind"] == "single" else rec["name"], name, bg))
        image_id += 1
    cornell.write_index(out, rows)
    return {"exported": image_id, "skipped_below_quota": skipped, "out": paths.relative(out)}


def ensure_exported(root: Path = DEFAULT_OUT, out: Path = EXPORT_ROOT, progress: bool = True,
                    require_quota: bool = True, point_cloud: bool = False) -> Path:
    """The Cornell-layout export of ``root`` under ``out`` (default ``data/cache/sim_cornell``), regenerated on
    first use — and again whenever the set of scene files or the options changed (a stamp ``out/.source.json``
    lists them with their sizes). Without ``point_cloud`` the ascii point clouds (12 MB an image) are left out:
    the reader then takes depth from ``d.tiff`` and the nominal Kinect intrinsics, which are the simulated
    camera's. Returns ``out``; read it with :mod:`grasplib.datasets.cornell`."""
    out = Path(out)
    files = sorted((Path(root) / "scenes").glob("*.json.gz"))
    stamp = json.dumps({"scenes": [[f.name, f.stat().st_size] for f in files], "require_quota": require_quota,
                        "point_cloud": point_cloud, "format": FORMAT, "export": EXPORT_FORMAT}, sort_keys=True)
    stamp_file = out / ".source.json"
    if stamp_file.is_file() and stamp_file.read_text() == stamp and (out / "z.txt").is_file():
        return out
    if stamp_file.is_file():  # a stale export of ours: clear its images so none of an older build survives
        for old in sorted(out.glob("[0-9][0-9]")):
            shutil.rmtree(old)
    export(root, out, progress=progress, require_quota=require_quota, point_cloud=point_cloud)
    atomic_write(stamp_file, stamp.encode())
    return out


def quality_check(records: list[dict], tries: int = 5, seed: int = 1, max_per_image: int = 3,
                  progress: bool = False) -> dict:
    """Re-execute up to ``max_per_image`` positives and negatives of each record ``tries`` times under fresh
    perturbations (generator ``[seed, 5000 + candidate index]``). Returns success counts of both."""
    from tqdm import tqdm

    from . import labelling as lab
    from . import objects as objs
    from . import scene as sc

    catalogue = objs.load_catalogue()
    tally = {"positive": [0, 0], "negative": [0, 0]}
    per_grade: dict[int, list[int]] = {}
    for rec in tqdm(records, disable=not progress, unit="image", desc="check"):
        spec = sc.SceneSpec.from_dict(rec["scene"])
        frame, world, bodies = sc.render_frame(spec, catalogue)
        try:
            labeller = lab.Labeller(world, bodies, frame.meta["camera"], frame.meta["ideal_depth"])
            for role, chosen in zip(("positive", "negative"), positives_negatives(rec), strict=True):
                for c in chosen[:max_per_image]:
                    idx = rec["candidates"].index(c)
                    r = labeller.label(c, seed, 5000 + idx, tries=tries)
                    tally[role][0] += sum(r["outcomes"])
                    tally[role][1] += len(r["outcomes"])
                    if role == "positive":
                        g = per_grade.setdefault(int(c["grade"]), [0, 0])
                        g[0] += sum(r["outcomes"])
                        g[1] += len(r["outcomes"])
        finally:
            world.close()
    return {"positive_successes": tally["positive"][0], "positive_trials": tally["positive"][1],
            "negative_successes": tally["negative"][0], "negative_trials": tally["negative"][1],
            "positive_by_grade": {str(k): v for k, v in sorted(per_grade.items())},
            "images": len(records), "tries": tries, "seed": seed, "max_per_image": max_per_image}


# ------------------------------------------------------------------------------------------------------------ CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    b = sub.add_parser("build", help="build or extend the labelled scenes (resumable)")
    b.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default data/sim)")
    d = BuildPlan()
    b.add_argument("--single", type=int, default=d.single, help="number of single-object scenes")
    b.add_argument("--clutter", type=int, default=d.clutter, help="number of clutter scenes (2–8 objects)")
    b.add_argument("--seed", type=int, default=d.seed)
    b.add_argument("--antipodal", type=int, default=d.antipodal, help="antipodal candidates per object (single)")
    b.add_argument("--random", type=int, default=d.random, help="random candidates per object (single)")
    b.add_argument("--near", type=int, default=d.near, help="near-miss candidates per object (single)")
    b.add_argument("--clutter-antipodal", type=int, default=d.clutter_antipodal)
    b.add_argument("--clutter-random", type=int, default=d.clutter_random)
    b.add_argument("--clutter-near", type=int, default=d.clutter_near)
    b.add_argument("--rounds", type=int, default=d.rounds, help="candidate rounds at most per scene")
    b.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local processes (default: all cores)")
    b.add_argument("--scheduler", default=None, help="Dask distributed scheduler address (tcp://host:port)")
    b.add_argument("--no-progress", action="store_true")
    e = sub.add_parser("export", help="render the scenes and write them in Cornell layout")
    e.add_argument("--from", dest="source", type=Path, default=DEFAULT_OUT)
    e.add_argument("--out", type=Path, default=EXPORT_ROOT)
    e.add_argument("--kind", choices=("single", "clutter"), default=None)
    e.add_argument("--no-point-cloud", action="store_true")
    c = sub.add_parser("check", help="label quality check: re-execute positives and negatives")
    c.add_argument("--from", dest="source", type=Path, default=DEFAULT_OUT)
    c.add_argument("--images", type=int, default=40, help="first N single-object scenes")
    c.add_argument("--tries", type=int, default=5)
    c.add_argument("--seed", type=int, default=1)
    c.add_argument("--out", type=Path, default=None, help="write the result JSON here")


def run(args: argparse.Namespace) -> int:
    from ..cli import UserError

    if args.action == "build":
        for flag in ("single", "clutter", "antipodal", "random", "near", "workers", "rounds"):
            if getattr(args, flag) < 0:
                raise UserError(f"--{flag} must be >= 0, got {getattr(args, flag)}")
        plan = BuildPlan(seed=args.seed, single=args.single, clutter=args.clutter, antipodal=args.antipodal,
                         random=args.random, near=args.near, clutter_antipodal=args.clutter_antipodal,
                         clutter_random=args.clutter_random, clutter_near=args.clutter_near, rounds=args.rounds)
        result = build(plan, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.no_progress)
    elif args.action == "export":
        if not (args.source / "scenes").is_dir():
            raise UserError(f"{paths.relative(args.source)} holds no scenes/ folder: run `dataset build` first")
        result = export(args.source, args.out, args.kind, point_cloud=not args.no_point_cloud)
    else:
        recs = load_records(args.source, "single")[: args.images]
        if not recs:
            raise UserError(f"no single-object scenes under {paths.relative(args.source)}")
        result = quality_check(recs, tries=args.tries, seed=args.seed, progress=True)
        if args.out:
            atomic_write(Path(args.out), (json.dumps(result, sort_keys=True, indent=1) + "\n").encode())
    print(json.dumps(result, sort_keys=True))
    return 0
