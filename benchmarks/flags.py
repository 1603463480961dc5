"""The flags the heavy benchmarks share: which world, and where the scenes run."""

from __future__ import annotations

import argparse

from sim.commands.scene import WorldFlags
from sim.parallel import ParallelError, Parallelism


def add_record_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--record", action="store_true",
                        help="also write the output whole to benchmarks/results/ (make bench)")


def add_parallel_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, default=None,
                        help="local Ray worker processes (default: this process)")
    parser.add_argument("--ray-address", default=None, help="an existing Ray cluster")


def parallelism_of(args: argparse.Namespace, prog: str) -> Parallelism:
    """The `Parallelism` of ``--workers`` and ``--ray-address``; a one-line exit on bad
    values."""
    try:
        return Parallelism(args.workers, args.ray_address)
    except ParallelError as err:
        raise SystemExit(f"{prog}: error: {err}") from None


def add_world_and_parallel_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-textures", action="store_true", help="flat-coloured world")
    parser.add_argument("--no-depth-noise", action="store_true",
                        help="perfect images (no depth noise, no RGB sensor model)")
    add_parallel_flags(parser)
    parser.add_argument("--masks", choices=("detector", "renderer"), default="detector",
                        help="instance masks from the learned detector (default) or the"
                             " renderer (labelled: an easier world)")


def parse_rows(text: str, prog: str) -> list[tuple[str, int]]:
    """``--rows`` ("layout:objects,..." e.g. "packed:5,pile:10") as (layout, count) pairs; a
    one-line exit naming the bad row otherwise."""
    from scenes.layout import LAYOUTS, MAX_OBJECTS

    rows = []
    for row in text.split(","):
        layout, _, count = row.partition(":")
        if layout not in LAYOUTS or not count.isdigit() or not 1 <= int(count) <= MAX_OBJECTS:
            raise SystemExit(f"{prog}: error: --rows entry {row!r} is not layout:objects with a"
                             f" layout of {', '.join(LAYOUTS)} and 1-{MAX_OBJECTS} objects")
        rows.append((layout, int(count)))
    return rows


def episode_detector(masks: str, estimator_name: str):
    """The detector an episode perceives with: the shipped one (loaded once a process), or
    None for renderer masks and for the oracle (ground-truth poses need no masks)."""
    if masks == "renderer" or estimator_name == "oracle":
        return None
    from perception.estimation.registry import shared_detector

    return shared_detector()


def world_and_parallelism(args: argparse.Namespace, prog: str
                          ) -> tuple[WorldFlags, Parallelism, str]:
    """The world flags, the parallelism (a one-line exit on bad values) and a label of the
    world for the report's title."""
    flags = WorldFlags(textures=not args.no_textures, depth_noise=not args.no_depth_noise)
    parallelism = parallelism_of(args, prog)
    masks = "detector masks" if args.masks == "detector" else "renderer masks (easier world)"
    if "oracle" in {name.partition("+")[0] for name in args.estimators.split(",")}:
        masks += " (the oracle's rows: ground-truth poses and shapes, renderer masks)"
    label = ", ".join([("textured" if flags.textures else "flat colours (easier world)"),
                       ("sensor noise" if flags.depth_noise else "perfect images (easier world)"),
                       masks])
    return flags, parallelism, label
