"""Disjoint seed ranges of the train, val and test splits: the one place they are fixed.

An instance is a function of (category, instance seed); a split owns a range of
instance seeds, so nothing evaluated on val or test was seen in training.
Scene layouts have their own seeds (`scene_seed_for`), in disjoint ranges too.
"""

from __future__ import annotations

from typing import Literal

SPLITS = ("train", "val", "test")
Split = Literal["train", "val", "test"]
"""A split name, as the commands' ``--split`` flags take it."""

INSTANCE_SEEDS: dict[str, range] = {
    "train": range(0, 1_000_000),
    "val": range(1_000_000, 1_000_000 + 200),
    "test": range(2_000_000, 2_000_000 + 400),
}
"""Instance seeds of each split. Val and test hold a few hundred instances per category."""

SCENE_SEEDS: dict[str, range] = {
    "train": range(0, 1 << 30),
    "val": range(1 << 30, (1 << 30) + 1_000_000),
    "test": range(1 << 31, (1 << 31) + 1_000_000),
}
"""Scene-layout seeds of each split."""


def _pick(ranges: dict[str, range], split: str, index: int) -> int:
    if split not in ranges:
        raise ValueError(f"unknown split {split!r}; choose from {', '.join(SPLITS)}")
    seeds = ranges[split]
    return seeds[int(index) % len(seeds)]


def instance_seed_for(split: str, index: int) -> int:
    """The ``index``-th instance seed of ``split`` (wraps around its range)."""
    return _pick(INSTANCE_SEEDS, split, index)


def scene_seed_for(split: str, index: int) -> int:
    """The ``index``-th scene seed of ``split``."""
    return _pick(SCENE_SEEDS, split, index)


def split_of_instance(seed: int) -> str:
    """Which split an instance seed belongs to."""
    for name, seeds in INSTANCE_SEEDS.items():
        if seed in seeds:
            return name
    raise ValueError(f"instance seed {seed} is in no split")
