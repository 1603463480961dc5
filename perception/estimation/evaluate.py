"""eval-pose: the NOCS metrics of an estimator, the geometric baseline and an oracle check,
all on the same rendered test frames (held-out instances and scenes).

For the learned estimator with its table refinement on, the network's own
estimates (before the refinement) are scored as well, from the same forward
pass: the table shows what the network does and what the refinement adds.

With ``masks="detector"`` the same frames are also perceived through the
learned detector: its detections' estimates are scored as the field does
(`perception.metrics.nocs_map`, mAP) and, beside the renderer-mask accuracies, as
accuracies over the objects (each object takes the detection whose mask
overlaps it best at mask IoU >= 0.5; an object with none is a miss).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.estimation.registry import EstimatorSpec
from perception.metrics.mask_ap import match_masks
from perception.metrics.nocs import evaluate_object, markdown_table, summarise
from perception.pose.checkpoint import shown_path
from perception.types import Detection
from sim.parallel import Parallelism, run_tasks

ORACLE_NOTE = "ground-truth poses through the metric code: must read 100"


def frame_detections(world, view) -> tuple[list, list[Detection]]:
    """The visible objects of a view and their detections from the instance masks."""
    objects = [o for o in world.objects if view.mask(o.id).any()]
    return objects, [Detection(view.mask(o.id), o.category) for o in objects]


FRAMES_PER_TASK = 24
"""Frames one evaluation task renders and scores: a multiple of the views per scene, so
the chunks group frames into scenes as one serial pass does."""


@dataclass(frozen=True)
class EvalSetup:
    """What every chunk of an evaluation renders and scores (picklable, for Ray workers)."""

    split: str = "test"
    min_points: int = 64
    sensor: bool = True
    textures: bool = True
    layout: str = "spread"
    max_objects: int = 6
    masks: str = "renderer"
    """renderer, or detector: also score the learned detector's detections."""
    detector: str | None = None
    """Detector checkpoint (None: the shipped one)."""


def evaluate(estimator, frames: int, split: str = "test", min_points: int = 64,
             progress: bool = True, sensor: bool = True, textures: bool = True,
             layout: str = "spread", max_objects: int = 6,
             parallelism: Parallelism = Parallelism(), masks: str = "renderer",
             detector: str | None = None) -> dict:
    """Metrics JSON of docs/design.md for ``estimator`` on ``frames`` rendered frames.

    Objects with fewer than ``min_points`` valid depth pixels (hidden by others)
    are left out, as in the training data. ``sensor`` and ``textures`` choose the
    world (both on: the one users see), ``layout`` the scenes (of 1 to ``max_objects``
    objects); the summary's ``world`` says which. ``estimator`` is an estimator, or an
    `EstimatorSpec` that each worker loads when the chunks run on Ray (``parallelism``);
    either way the chunks' results join in frame order, so the numbers are the same.
    """
    setup = EvalSetup(split, min_points, sensor, textures, layout, max_objects, masks,
                      detector)
    chunks = [range(k, min(k + FRAMES_PER_TASK, frames))
              for k in range(0, frames, FRAMES_PER_TASK)]
    if not parallelism.serial and not isinstance(estimator, EstimatorSpec):
        raise TypeError("evaluating on Ray workers needs an EstimatorSpec they can load")
    start = time.perf_counter()
    run = run_tasks(evaluate_chunk, [(estimator, setup, c) for c in chunks], parallelism,
                    desc=f"eval-pose {split}", unit="frame",
                    weights=[len(c) for c in chunks], progress=progress)
    parts = run.results
    results = {k: [r for part in parts for r in part[k]]
               for k in ("model", "network", "baseline", "oracle")}
    est = _loaded(estimator)
    split_network = _splits_network(est)
    summary = summarise(results["model"])
    summary.update(estimator=getattr(est, "name", type(est).__name__),
                   split=split, frames=frames,
                   invalid_estimates=sum(part["invalid"] for part in parts),
                   world={"textures": textures, "sensor": sensor, "layout": layout},
                   baseline=summarise(results["baseline"]),
                   **({"network_only": summarise(results["network"])} if split_network else {}),
                   oracle={"note": ORACLE_NOTE, **summarise(results["oracle"])["mean"]},
                   seconds=time.perf_counter() - start, retries=run.retries)
    summary["world"]["masks"] = masks
    if masks == "detector":
        summary["detector"] = _detector_summary(parts, split_network)
    return summary


def _detector_summary(parts: list[dict], split_network: bool) -> dict:
    from perception.metrics.nocs_map import NocsMAP

    out = {"checkpoint": parts[0]["detector_checkpoint"] if parts else None,
           "ms_per_frame": float(np.mean([t for p in parts for t in p["detector_ms"]]))}
    for name in ("model", "network") if split_network else ("model",):
        m = NocsMAP()
        for part in parts:
            for record in part["map_records"][name]:
                m.add(record)
        out[f"{name}_map"] = m.summary()
        out[f"{name}_accuracy"] = summarise([r for p in parts for r in p[f"detector_{name}"]])
    return out


def _loaded(estimator):
    """The estimator itself, or the one an `EstimatorSpec` names (loaded once a process)."""
    return estimator.shared() if isinstance(estimator, EstimatorSpec) else estimator


def _splits_network(estimator) -> bool:
    table = getattr(estimator, "table", None)
    return table is not None and table.enabled


def evaluate_chunk(estimator, setup: EvalSetup, frames: range) -> dict:
    """Per-object results of the frames ``frames`` (one evaluation task)."""
    from perception.estimation.baseline import GeometricBaseline
    from perception.shards import iter_frames

    estimator = _loaded(estimator)
    baseline = GeometricBaseline()
    results: dict = {"model": [], "network": [], "baseline": [], "oracle": [], "invalid": 0}
    detector = None
    if setup.masks == "detector":
        from perception.estimation.registry import shared_detector

        detector = shared_detector(setup.detector)
        results.update(detector_model=[], detector_network=[], detector_ms=[],
                       map_records={"model": [], "network": []},
                       detector_checkpoint=str(detector.checkpoint))
    split_network = _splits_network(estimator)
    views = iter_frames(setup.split, frames, max_objects=setup.max_objects,
                        sensor=setup.sensor, textures=setup.textures, layout=setup.layout)
    for _, world, view in views:
        objects, dets = frame_detections(world, view)
        keep = [i for i, o in enumerate(objects)
                if int((view.mask(o.id) & (view.depth > 0)).sum()) >= setup.min_points]
        objects, dets = [objects[i] for i in keep], [dets[i] for i in keep]
        if not objects:
            continue
        T_cam_world = np.linalg.inv(view.T_world_cam)
        truths = []
        for o in objects:
            T = T_cam_world @ world.T_world_obj(o)
            truths.append((T[:3, :3], T[:3, 3], o.instance.size))
        if split_network:
            network = estimator.estimate_network(view.rgb, view.depth, view.K, dets)
            estimates = {"network": network,
                         "model": estimator.refine(network, view.depth, view.K, dets)}
        else:
            estimates = {"model": estimator.estimate(view.rgb, view.depth, view.K, dets)}
        estimates["baseline"] = baseline.estimate(view.rgb, view.depth, view.K, dets)
        for name, frame_estimates in estimates.items():
            for o, e, gt in zip(objects, frame_estimates, truths, strict=True):
                if not e.valid:
                    results["invalid"] += name == "model"
                    # An invalid estimate is a miss at every threshold.
                    e_pose = (np.eye(3), np.zeros(3), np.full(3, 1e-6))
                else:
                    e_pose = (e.R, e.t, e.size)
                results[name].append(evaluate_object(o.category, e_pose, gt,
                                                     view.handle_visible.get(o.id, True)))
        for o, gt in zip(objects, truths, strict=True):
            results["oracle"].append(evaluate_object(o.category, gt, gt,
                                                     view.handle_visible.get(o.id, True)))
        if detector is not None:
            _score_detections(detector, estimator, view, objects, truths, split_network,
                              results)
    return results


def _score_detections(detector, estimator, view, objects, truths, split_network: bool,
                      results: dict) -> None:
    """The detector's detections of one view, estimated and scored both ways (mAP records,
    and accuracy over the objects by mask matching)."""
    from perception.estimation.masks import masks_for_pose
    from perception.metrics.nocs_map import FrameRecord

    start = time.perf_counter()
    found = detector.detect(view.rgb, view.depth)
    results["detector_ms"].append(1000 * (time.perf_counter() - start))
    dets = masks_for_pose(found, view.depth, view.K)
    if split_network:
        network = estimator.estimate_network(view.rgb, view.depth, view.K, dets)
        estimates = {"network": network,
                     "model": estimator.refine(network, view.depth, view.K, dets)}
    else:
        estimates = {"model": estimator.estimate(view.rgb, view.depth, view.K, dets)}
    visible = [view.handle_visible.get(o.id, True) for o in objects]
    owner = match_masks([view.mask(o.id) for o in objects], found)  # the detector's own masks
    for name, frame_estimates in estimates.items():
        valid = [(d, e) for d, e in zip(dets, frame_estimates, strict=True) if e.valid]
        results["map_records"][name].append(FrameRecord(
            [e.category for _, e in valid], [(e.R, e.t, e.size) for _, e in valid],
            [d.score for d, _ in valid], [o.category for o in objects], truths, visible))
        for k, (o, gt) in enumerate(zip(objects, truths, strict=True)):
            e = frame_estimates[owner[k]] if owner[k] >= 0 else None
            pose = (e.R, e.t, e.size) if e is not None and e.valid else \
                (np.eye(3), np.zeros(3), np.full(3, 1e-6))
            results[f"detector_{name}"].append(evaluate_object(o.category, pose, gt,
                                                               visible[k]))


def report(summary: dict, checkpoint: str | Path | None) -> str:
    """Markdown: the estimator's table, the baseline's, and the oracle check."""
    oracle = ", ".join(f"{k} {v:.1f}" for k, v in summary["oracle"].items()
                       if k in ("iou75", "5deg2cm"))
    network = summary.get("network_only")
    refined = " + table refinement" if network else ""
    world = summary.get("world", {})
    looks = ", ".join([("textured" if world.get("textures", True) else "flat colours"),
                       ("sensor noise" if world.get("sensor", True) else "perfect images"),
                       f"{world.get('layout', 'spread')} scenes"])
    return "\n\n".join([
        f"World: {looks}; {summary['n_objects']} objects of the {summary['split']} split.",
        markdown_table(summary, f"{summary['estimator']}{refined}"
                                f" ({shown_path(checkpoint)})"),
        *([markdown_table(network, "the network alone (same forward pass, before the table"
                                   " refinement)")] if network else []),
        markdown_table(summary["baseline"], "geometric baseline (same frames)"),
        f"Oracle check ({ORACLE_NOTE}): {oracle}.",
        *_detector_tables(summary),
    ]) + "\n"


def _detector_tables(summary: dict) -> list[str]:
    """With ``masks="detector"``: the same estimator on the detector's detections, as
    accuracies over the objects and as NOCS mAP."""
    det = summary.get("detector")
    if det is None:
        return []
    tables = [f"With the learned detector ({shown_path(det['checkpoint'])},"
              f" {det['ms_per_frame']:.0f} ms a"
              " frame) on the same frames:"]
    for name, label in (("model", summary["estimator"]), ("network", "the network alone")):
        if f"{name}_map" not in det:
            continue
        tables.append(markdown_table(
            det[f"{name}_accuracy"], f"{label}, detector masks",
            "accuracies in %: each object scored by the detection matched to it at mask IoU"
            " >= 0.5, a miss when none is"))
        tables.append(markdown_table(
            det[f"{name}_map"], f"{label}, detector masks: NOCS mAP",
            f"AP in %, {det[f'{name}_map']['n_predictions']} predictions; the reference"
            " code's matching; legacy IoU columns not computed"))
    return tables
