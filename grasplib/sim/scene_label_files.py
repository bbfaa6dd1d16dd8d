"""The per-scene labels files of the physics labellers, and the resumable run that writes them.

Le 2010's contact candidates (:mod:`grasplib.sim.le_labelling`) and Saxena 2008's configurations
(:mod:`grasplib.sim.saxena_labelling`) are labelled the same way on the dataset's scenes; only what a scene's
labels are differs. A labeller describes itself by a :class:`SceneLabelFiles` (its ``label_scene``, plan dataclass,
file format, name and command) and this module does the rest for both:

* One gzipped JSON file per scene, ``<out>/<scene>.json.gz``, encoded by :func:`grasplib.sim.dataset.encode`
  (sorted keys, no timestamp: the same labels give the same bytes) and written atomically
  (:func:`grasplib.files.atomic_write`). :meth:`SceneLabelFiles.decode` reads one back and refuses, naming the file,
  one that is unreadable or not of the labeller's format.
* :meth:`SceneLabelFiles.run_labels` is resumable: it first removes a killed run's unfinished writes; a scene whose
  file holds every asked hand is skipped, one that lacks a hand gets it labelled and merged into the file's other
  hands, and a file labelled with another plan stops the run. A hand's labels record the hand they were made with
  (:func:`hand_spec`); labels of a hand since changed count as missing and are made again. Scenes run on
  ``jobs`` local processes (:mod:`grasplib.sim.local_jobs`) behind a tqdm bar; it returns the counts.
* :meth:`SceneLabelFiles.add_arguments` and :meth:`SceneLabelFiles.run` are the command's flags and its ``run``.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from .. import paths
from ..files import atomic_write, remove_unfinished
from . import dataset as ds
from . import local_jobs


def hand_spec(hand: str) -> dict | None:
    """What ``hand``'s labels record of the hand itself, as JSON would read it back: the three-finger hand's
    geometry, limits and dynamics (:class:`grasplib.sim.three_finger.ThreeFingerHand`). ``None`` for the parallel
    gripper, whose settings are the dataset record's trial settings, in every file already."""
    if hand != "three-finger":
        return None
    from .three_finger import ThreeFingerHand

    return json.loads(json.dumps(asdict(ThreeFingerHand())))


def _task(label_scene: Callable, record: dict, plan, hands: tuple[str, ...], previous: dict | None
          ) -> tuple[str, bytes]:
    """One scene's file bytes: its labels for ``hands``, merged into ``previous`` (the file's other hands)."""
    new = label_scene(record, plan, hands)
    if previous is not None:
        new["hands"] = {**previous["hands"], **new["hands"]}
    return record["name"], ds.encode(new)


@dataclass(frozen=True)
class SceneLabelFiles:
    """A labeller's labels files: ``label_scene(record, plan, hands) -> dict`` labels one dataset scene record
    (the dict holds ``format``, ``plan`` as ``asdict(plan)`` and ``hands``: hand → its labels); ``plan`` is its
    frozen plan dataclass, ``format`` the files' format number, ``hands`` every hand in order; ``called`` names
    the files in errors ("Le 2010"), ``command`` the CLI command and its progress bar ("le-labels");
    ``plan_flags`` the plan's integer fields the command sets beside ``seed`` (field → help), ``out_help`` the
    default output folder as the help prints it."""

    label_scene: Callable
    plan: type
    format: int
    hands: tuple[str, ...]
    called: str
    command: str
    plan_flags: tuple[tuple[str, str], ...]
    out_help: str

    def decode(self, path: Path) -> dict:
        """A labels file; ``ValueError`` naming it when it is unreadable or not one of ours."""
        try:
            data = json.loads(gzip.decompress(Path(path).read_bytes()))
        except (OSError, EOFError, ValueError) as e:  # EOFError: a truncated gzip stream
            raise ValueError(f"{paths.relative(path)}: not a readable {self.called} labels file ({e}); delete it "
                             "to relabel the scene") from e
        if not isinstance(data, dict) or data.get("format") != self.format or not isinstance(data.get("hands"), dict):
            raise ValueError(f"{paths.relative(path)}: not a {self.called} labels file of format {self.format}; "
                             "delete it to relabel the scene")
        return data

    def hand_entry(self, out: Path, scene: str, hand: str) -> tuple[dict, Path] | None:
        """``hand``'s part of ``scene``'s file under ``out`` and the file's path, or ``None`` when the scene has no
        file or no labels for that hand; ``ValueError`` naming a corrupt file."""
        path = Path(out) / f"{scene}.json.gz"
        if not path.is_file():
            return None
        entry = self.decode(path)["hands"].get(hand)
        return None if entry is None else (entry, path)

    def run_labels(self, records: list[dict], plan, hands: tuple[str, ...], out: Path, jobs: int = 1,
                   progress: bool = False) -> dict:
        """Label ``records`` (dataset scene records) into ``out``, skipping the scenes whose file holds every one
        of ``hands``; ``jobs`` local processes. Returns counts; ``UserError`` for a corrupt file or one labelled
        with another plan."""
        from tqdm import tqdm

        from ..cli import UserError

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        remove_unfinished(out)  # a killed run's unfinished writes
        todo = []
        for rec in records:
            f = out / f"{rec['name']}.json.gz"
            previous = None
            if f.is_file():
                try:
                    previous = self.decode(f)
                except ValueError as e:
                    raise UserError(str(e)) from e
                if previous.get("plan") != asdict(plan):
                    raise UserError(f"{paths.relative(f)} was labelled with {previous.get('plan')}, this run asks "
                                    f"for {asdict(plan)}: use another output folder or the same parameters")
            missing = tuple(h for h in hands if previous is None or h not in previous["hands"]
                            or previous["hands"][h].get("hand") != hand_spec(h))
            if missing:
                todo.append((rec, missing, previous))
        bar = tqdm(total=len(records), initial=len(records) - len(todo), disable=not progress, unit="scene",
                   desc=self.command)
        tasks = [(self.label_scene, rec, plan, missing, prev) for rec, missing, prev in todo]
        try:
            for name, data in local_jobs.results(_task, tasks, jobs):
                atomic_write(out / f"{name}.json.gz", data)
                bar.update()
        finally:
            bar.close()
        return {"scenes": len(records), "written": len(todo), "already_done": len(records) - len(todo),
                "out": paths.relative(out)}

    # -------------------------------------------------------------------------------------------------------- CLI
    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """The command's flags: the scenes, hands, jobs and folders, and the plan's ``seed`` and ``plan_flags``."""
        d = self.plan()
        parser.add_argument("--scenes", type=int, default=None, help="first N scenes of the kind (default: all)")
        parser.add_argument("--kind", choices=("single", "clutter"), default="single")
        parser.add_argument("--jobs", type=int, default=1, help="local processes")
        parser.add_argument("--hand", choices=(*self.hands, "both"), default="both")
        for field, help_ in self.plan_flags:
            parser.add_argument(f"--{field.replace('_', '-')}", type=int, default=getattr(d, field), help=help_)
        parser.add_argument("--seed", type=int, default=d.seed)
        parser.add_argument("--from", dest="source", type=Path, default=ds.DEFAULT_OUT,
                            help="the dataset (data/sim)")
        parser.add_argument("--out", type=Path, default=None, help=f"output folder (default {self.out_help})")
        parser.add_argument("--no-progress", action="store_true")

    def run(self, args: argparse.Namespace, out: Path) -> int:
        """The command: the first ``--scenes`` records of ``--kind`` labelled into ``--out`` (else ``out``);
        prints the counts as one JSON line."""
        from ..cli import UserError

        for flag in ("scenes", "jobs", *(field for field, _ in self.plan_flags)):
            value = getattr(args, flag)
            if value is not None and value < 0:
                raise UserError(f"--{flag.replace('_', '-')} must be >= 0, got {value}")
        if not (args.source / "scenes").is_dir():
            raise UserError(f"{paths.relative(args.source)} holds no scenes/ folder: run `dataset build` first")
        records = sorted(ds.load_records(args.source, args.kind), key=lambda r: r["index"])[: args.scenes]
        hands = self.hands if args.hand == "both" else (args.hand,)
        plan = self.plan(seed=args.seed, **{field: getattr(args, field) for field, _ in self.plan_flags})
        result = self.run_labels(records, plan, hands, out if args.out is None else args.out,
                                 jobs=max(1, args.jobs or os.cpu_count() or 1), progress=not args.no_progress)
        print(json.dumps(result, sort_keys=True))
        return 0
