"""Clustering rules: cracks that must and must not join an event."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mcsflow.ae.cluster import cluster_cracks
from mcsflow.ae.run import analyse_run
from mcsflow.ae.synthetic import StoreBuilder
from mcsflow.config.ae import AEConfig

from ._stores import contact


def _run(
    steps: list[int],
    discs: list[tuple[int, int]],
    rule: str,
    *,
    xy: list[tuple[float, float]] | None = None,
    rings: list[list[int]] | None = None,
    duration: int = 10,
    radius: float = 1e-4,
) -> np.ndarray:
    n = len(steps)
    xy = xy or [(0.0, 0.0)] * n
    rings = rings or [[] for _ in range(n)]
    ptr = np.concatenate([[0], np.cumsum([len(r) for r in rings])]).astype(np.int64)
    ring = np.array([d for r in rings for d in r], dtype=np.int64)
    cl = cluster_cracks(
        np.array(steps, np.int64),
        np.array([p[0] for p in xy]),
        np.array([p[1] for p in xy]),
        np.array([d[0] for d in discs], np.int64),
        np.array([d[1] for d in discs], np.int64),
        np.full(n, radius),
        np.full(n, radius),
        np.full(n, duration, np.int64),
        rule,
        3.0,
        ptr,
        ring,
    )
    return cl.event


@pytest.mark.parametrize("rule", ["shared_disc", "contact", "distance"])
def test_shared_disc_within_window_joins(rule: str) -> None:
    far = [(0.0, 0.0), (1.0, 1.0)]  # far apart: only the shared disc can join them
    assert list(_run([0, 10], [(1, 2), (2, 3)], rule, xy=far)) == [0, 0]  # step 10 = window end
    assert list(_run([0, 11], [(1, 2), (2, 3)], rule, xy=far)) == [0, 1]  # one step too late


def test_join_extends_the_window() -> None:
    # 0 opens [0, 10]; 8 joins -> [0, 18]; 17 joins through disc 3
    assert list(_run([0, 8, 17], [(1, 2), (2, 3), (3, 4)], "shared_disc")) == [0, 0, 0]
    # without the middle crack the third one is a new event
    assert list(_run([0, 17], [(1, 2), (3, 4)], "shared_disc")) == [0, 1]


def test_touching_crack_joins_only_under_contact_rule() -> None:
    # crack 2 breaks bond (5, 6); disc 5 touches source disc 2 of crack 1 (ring of crack 1)
    kw = {"xy": [(0.0, 0.0), (1.0, 1.0)], "rings": [[5, 9], [2, 7]]}
    assert list(_run([0, 3], [(1, 2), (5, 6)], "shared_disc", **kw)) == [0, 1]
    assert list(_run([0, 3], [(1, 2), (5, 6)], "contact", **kw)) == [0, 0]
    # neither sharing nor touching
    kw2 = {"xy": [(0.0, 0.0), (1.0, 1.0)], "rings": [[9], [7]]}
    assert list(_run([0, 3], [(1, 2), (5, 6)], "contact", **kw2)) == [0, 1]


def test_distance_rule() -> None:
    r = 1e-4
    near = [(0.0, 0.0), (2.9 * r, 0.0)]
    far = [(0.0, 0.0), (3.1 * r, 0.0)]
    assert list(_run([0, 3], [(1, 2), (5, 6)], "distance", xy=near, radius=r)) == [0, 0]
    assert list(_run([0, 3], [(1, 2), (5, 6)], "distance", xy=far, radius=r)) == [0, 1]
    assert list(_run([0, 3], [(1, 2), (5, 6)], "contact", xy=near, radius=r)) == [0, 1]


def test_events_are_numbered_in_time_order_whatever_the_row_order() -> None:
    ev = _run([30, 0, 15], [(7, 8), (1, 2), (3, 4)], "shared_disc")
    assert list(ev) == [2, 0, 1]


def test_cracks_of_one_step_cluster_whatever_their_row_order() -> None:
    """A (1, 2), B (2, 3), C (3, 4) break in one step: A and C share nothing, B links them, so
    they are one event in every row order (visited row by row, A then C then B would give 2).
    With D (8, 9) unrelated in the same step: two events, numbered by crack point x."""
    import itertools

    xy = {"A": (0.0, 0.0), "B": (1e-3, 0.0), "C": (2e-3, 0.0), "D": (-5e-3, 0.0)}
    bodies = {"A": (1, 2), "B": (2, 3), "C": (3, 4), "D": (8, 9)}
    for perm in itertools.permutations("ABCD"):
        ev = _run([7] * 4, [bodies[k] for k in perm], "shared_disc", xy=[xy[k] for k in perm])
        got = dict(zip(perm, ev.tolist(), strict=True))
        assert got == {"D": 0, "A": 1, "B": 1, "C": 1}, perm


def test_two_cracks_in_a_store_cluster_or_not(tmp_path: Path) -> None:
    """End to end: the same two cracks give one event or two depending on the rule."""
    w = 10
    b = StoreBuilder(window_max=w, timestep=1e-8)
    # crack 0: discs 1, 2 touching 5; crack 1: discs 5, 6 (touches disc 2 via contact 5-2)
    b.add_crack(0, 0.0, 0.0, 1, 2, [contact(2, 5, (1e-4, 0.0), (1.0, 0.0), w)])
    b.add_crack(4, 2e-3, 0.0, 5, 6, [contact(5, 2, (1e-4, 0.0), (-1.0, 0.0), w)])
    path = tmp_path / "two.zarr"
    b.write(path)
    ev = analyse_run(path, AEConfig(window="steps", window_steps=w, cluster="contact"), workers=0)
    assert ev.sizes["event"] == 1 and int(ev.n_cracks[0]) == 2
    assert float(ev.x[0]) == pytest.approx(1e-3)
    ev = analyse_run(
        path, AEConfig(window="steps", window_steps=w, cluster="shared_disc"), workers=0
    )
    assert ev.sizes["event"] == 2
    assert list(ev.start_step.values) == [0, 4]
    assert list(ev.first_crack.values) == [0, 1]
