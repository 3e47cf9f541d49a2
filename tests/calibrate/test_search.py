"""The search on cheap synthetic objectives with known optima (no DEM).

The synthetic model is the structure the search assumes, with noise: ln y = c(level) + J x
(+ a shape term the scalings cannot reach), ensemble means perturbed by seeded Gaussian noise
of the size of a real 3-member ensemble's standard error (1-2 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.calibrate.search import Observation, SearchConfig, search

TARGETS = {"peak_stress": 4.61e6, "modulus": 1.32e9, "peak_strain": 3.5e-3}
NAMES = list(TARGETS)
# "true" exponents differ from the search's prior (moduli exponent of sigma_p, strength
# exponent of E) so that the fit has to learn them
J_TRUE = np.array([[-0.35, 0.92], [1.02, 0.08], [-1.30, 0.95]])


def make_objective(
    rng: np.random.Generator, *, noise: float, offsets: list[np.ndarray], curvature: float = 0.0
):
    """An evaluate(level, scalings, shape, index) with level intercepts ``offsets``.

    ``curvature``: eps_p carries an extra factor exp(curvature * (theta - 0.3)^2 ... ) of the
    shape parameter theta, the only way to remove its misfit.
    """
    calls: list[tuple[int, dict[str, float], dict[str, float]]] = []

    def evaluate(level: int, scal: dict[str, float], shape: dict[str, float], index: int):
        calls.append((level, dict(scal), dict(shape)))
        x = np.log([scal["stiffness"], scal["strength"]])
        logy = offsets[level] + J_TRUE @ x
        if shape:
            th = shape["bonding.gap_ratio"]
            logy[2] += curvature * (th - 0.30)
        mean = np.exp(logy) * (1.0 + noise * rng.standard_normal(3))
        return Observation(
            mean=dict(zip(NAMES, mean, strict=True)),
            std={k: noise * math.sqrt(3) * v for k, v in zip(NAMES, mean, strict=True)},
            n=3,
        )

    evaluate.calls = calls  # type: ignore[attr-defined]
    return evaluate


def exact_offsets(eps_factor: float = 1.0) -> np.ndarray:
    """Intercepts for which x* = (ln 1.4, ln 0.9) meets the targets (eps_p times a factor)."""
    x_star = np.log([1.4, 0.9])
    t = np.log(list(TARGETS.values()))
    c = t - J_TRUE @ x_star
    c[2] += math.log(eps_factor)
    return c


def test_scalings_reach_a_reachable_optimum_in_few_evaluations(rng: np.random.Generator) -> None:
    ev = make_objective(rng, noise=0.005, offsets=[exact_offsets()])
    res = search(SearchConfig(targets=TARGETS, tol=0.02, max_evals=(6,)), ev)
    assert res.converged, res.message
    # known optimum: stiffness x 1.4, strength x 0.9; tolerance: 2 % on each target moves the
    # log factors by at most ~0.02 / |smallest singular value of J| ~ 0.03
    x = res.best.x
    assert abs(math.exp(x[0]) / 1.4 - 1) < 0.04 and abs(math.exp(x[1]) / 0.9 - 1) < 0.04
    # fewer evaluations than a population method's first generation
    assert len(res.records) <= 4


def test_fitted_jacobian_learns_the_strength_column(rng: np.random.Generator) -> None:
    ev = make_objective(
        rng, noise=0.002, offsets=[exact_offsets() - J_TRUE @ np.array([0.4, -0.3])]
    )
    # full first steps: this test isolates the fit of J from the damped first step (which puts
    # the first two points closer together and so pins the strength column less after 3-4 points)
    res = search(SearchConfig(targets=TARGETS, tol=0.005, max_evals=(6,), first_step=1.0), ev)
    # the prior says strength does not move E (0.0) and moves sigma_p by 1.0; the data say 0.08
    # and 0.92: after a few evaluations the fit is closer to the truth than the prior was
    assert abs(res.jacobian[1, 1] - 0.08) < 0.06
    assert abs(res.jacobian[0, 1] - 0.92) < 0.06


def test_levels_share_exponents_and_refit_the_intercept(rng: np.random.Generator) -> None:
    # the smaller specimen is stronger and softer (a size effect, here as if its strengths were
    # 15 % higher and its moduli 10 % lower): one or two evaluations at the larger one suffice
    small = exact_offsets() + J_TRUE @ np.array([math.log(0.9), math.log(1.15)])
    big = exact_offsets()
    ev = make_objective(rng, noise=0.005, offsets=[small, big])
    res = search(SearchConfig(targets=TARGETS, tol=0.02, levels=2, max_evals=(5, 3)), ev)
    assert res.converged and res.best.level == 1
    assert sum(1 for r in res.records if r.level == 1) <= 2


def test_least_squares_splits_an_unreachable_misfit(rng: np.random.Generator) -> None:
    # eps_p is 12 % above what any scaling can give together with sigma_p and E; the log-space
    # least squares spreads it over the three targets (each ~4 %, all within 10 %)
    ev = make_objective(rng, noise=0.002, offsets=[exact_offsets(eps_factor=1.12)])
    res = search(SearchConfig(targets=TARGETS, tol=0.01, max_evals=(6,)), ev)
    errs = [res.best.obs.mean[k] / v - 1 for k, v in TARGETS.items()]
    assert max(abs(e) for e in errs) < 0.07
    assert res.unreachable == pytest.approx(math.log(1.12) / 3, rel=0.3)


def test_shape_stage_finds_the_known_optimum(rng: np.random.Generator) -> None:
    # eps_p misfit of 30 % that only theta removes: ln eps_p += 2.0 (theta - 0.30); the
    # study starts at theta = 0.05 (0.5 below the optimum in natural units -> ln factor 0.5)
    c = exact_offsets()
    ev = make_objective(rng, noise=0.003, offsets=[c], curvature=1.0)
    cfg = SearchConfig(
        targets=TARGETS,
        tol=0.03,
        max_evals=(8,),
        shape=[("bonding.gap_ratio", 0.0, 0.6, 0.05)],
        shape_threshold=0.05,
        shape_evals=5,
    )
    res = search(cfg, ev)
    assert any(r.phase == "shape" for r in res.records)
    assert res.best.theta[0] == pytest.approx(0.30, abs=0.08)
    assert res.converged, res.message


def test_damped_first_step_survives_a_prior_of_the_wrong_sign() -> None:
    """A specimen on which stiffer means stronger (d ln sigma_p / d ln E* = +0.35, the prior
    says -0.26), starting 17 % weak and 35 % soft: the response of a 720-disc specimen, whose
    full first step took sigma_p from -17 % to +27 %. The synthetic model (no noise) repeats that
    overshoot with a full step (+31 %); half the step moves both targets toward the lab."""
    targets = {"peak_stress": 4.61e6, "modulus": 1.32e9}
    jac = np.array([[0.35, 1.0], [0.975, 0.0]])
    start = np.log([0.83 * 4.61e6, 0.65 * 1.32e9])

    def evaluate(level: int, scal: dict[str, float], shape: dict[str, float], index: int):
        y = np.exp(start + jac @ np.log([scal["stiffness"], scal["strength"]]))
        return Observation(
            mean=dict(zip(targets, y, strict=True)),
            std={k: 0.02 * v for k, v in zip(targets, y, strict=True)},
            n=2,
        )

    def first_two(first_step: float) -> list[dict[str, float]]:
        cfg = SearchConfig(targets=targets, tol=0.01, max_evals=(2,), first_step=first_step)
        recs = search(cfg, evaluate).records
        return [{k: abs(r.obs.mean[k] / v - 1) for k, v in targets.items()} for r in recs]

    before, full = first_two(1.0)
    assert full["peak_stress"] > before["peak_stress"]  # the premise: a full step overshoots
    before, damped = first_two(0.5)
    assert damped["peak_stress"] < before["peak_stress"]
    assert damped["modulus"] < before["modulus"]
