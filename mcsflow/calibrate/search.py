"""The calibration search, independent of the DEM (an evaluation is any callable).

The model's structure is used in two ways:

1. **Scalings, Gauss-Newton in log space.** The targets respond to the stiffness and strength
   scalings as power laws over the ranges that matter (measured: moduli x 1.5 gave E x 1.485,
   sigma_p x 0.90, eps_p x 0.61), so ``ln y = c + J ln s`` with one Jacobian ``J`` (targets x
   scalings). ``J`` is fitted by least squares to *every* evaluation so far, pulled towards a
   prior ``J0`` (ridge) so that it is defined from the first evaluation on; the intercept ``c``
   is fitted per *group* (specimen scale, shape parameters), because the size effect and the
   shape parameters move the level of the response but, to first order, not its exponents. A
   step solves the weighted linear least-squares problem ``min ||W (ln T - c - J x)||`` in a
   box trust region around the current point (:func:`scipy.optimize.lsq_linear`); while only
   one point has been measured, ``J`` is the prior's alone and the search takes ``first_step``
   (half) of that step, a damped first step that cannot overshoot as far. Each
   evaluation uses the same specimen seeds (common random numbers), so the differences between
   evaluations that fit ``J`` carry far less noise than the members' spread.

2. **What the scalings cannot reach: a derivative-free response surface.** The part of the
   residual outside the range of ``W J`` cannot be removed by any scaling (for instance
   eps_p against sigma_p / E, i.e. the pre-peak curvature). If it is larger than
   ``shape_threshold`` and shape parameters are given, it is minimised over them by a
   trust-region response-surface method: a quadratic (or, with few points, linear) surrogate
   fitted by least squares to all shape evaluations (the regression averages the noise), its
   minimiser in the trust region proposed next. This suits a noisy objective and a budget of a
   handful of evaluations; population methods (CMA-ES) need tens to hundreds.

All numbers are handled as logarithms of factors on the study's values (``x = ln s``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import lsq_linear, minimize

#: prior log-log sensitivities (rows: peak_stress, modulus, peak_strain; columns: stiffness,
#: strength). Stiffness column measured on one scale-0.1 specimen (moduli x 1.5 -> E x 1.485,
#: sigma_p x 0.90, eps_p x 0.61); strength column: sigma_p and eps_p proportional to the bond
#: strengths with the elastic response unchanged. Both columns are refitted from measurements.
PRIOR_JACOBIAN: dict[str, dict[str, float]] = {
    "peak_stress": {"stiffness": math.log(0.90) / math.log(1.5), "strength": 1.0},
    "modulus": {"stiffness": math.log(1.485) / math.log(1.5), "strength": 0.0},
    "peak_strain": {"stiffness": math.log(0.61) / math.log(1.5), "strength": 1.0},
}


@dataclass(frozen=True, slots=True)
class Observation:
    """An evaluation's ensemble: mean, sample std and members per target (SI units)."""

    mean: dict[str, float]
    std: dict[str, float]
    n: int


@dataclass(slots=True)
class Record:
    """One evaluation of the search history."""

    index: int
    group: Hashable
    level: int
    phase: str  # "scaling" or "shape"
    x: np.ndarray  # log scalings
    theta: np.ndarray  # shape parameters (natural units)
    obs: Observation


Evaluate = Callable[[int, dict[str, float], dict[str, float], int], Observation]
"""``evaluate(level, scalings, shape, index)``: one ensemble at those parameters."""


@dataclass(slots=True)
class SearchConfig:
    """Settings of :func:`search` (see the module docstring)."""

    targets: dict[str, float]
    scalings: tuple[str, ...] = ("stiffness", "strength")
    shape: Sequence[tuple[str, float, float, float]] = ()  # (key, low, high, start)
    levels: int = 1
    tol: float = 0.03
    max_evals: Sequence[int] = (4,)
    trust: float = math.log(2.0)  # largest step of a log scaling per iteration
    first_step: float = 0.5  # fraction taken of a step that rests on the prior Jacobian alone
    min_step: float = 0.005  # a proposed step below this means the scalings have converged
    prior: dict[str, dict[str, float]] = field(default_factory=lambda: dict(PRIOR_JACOBIAN))
    prior_sd: float = 0.5  # std of the prior on each Jacobian entry
    noise_floor: float = 0.01  # smallest std of a log ensemble mean (model error)
    bounds: tuple[float, float] = (math.log(0.1), math.log(10.0))  # on each log scaling
    shape_threshold: float = 0.10
    shape_evals: int = 4

    def __post_init__(self) -> None:
        if len(self.max_evals) == 1 and self.levels > 1:
            self.max_evals = tuple(self.max_evals) * self.levels
        if len(self.max_evals) != self.levels:
            raise ValueError("max_evals: give one number or one per level")


@dataclass(slots=True)
class SearchResult:
    """History of the search and its outcome."""

    records: list[Record]
    best: Record
    jacobian: np.ndarray  # (targets, scalings) at the end
    converged: bool
    message: str
    unreachable: float  # the scaling-unreachable residual at the best point (log units)


class LogLinearModel:
    """``ln y_t = c_t[group] + J_t . x``, fitted per target with a ridge prior on ``J``."""

    def __init__(self, cfg: SearchConfig) -> None:
        self.cfg = cfg
        self.targets = list(cfg.targets)
        self.J0 = np.array(
            [[cfg.prior.get(t, {}).get(s, 0.0) for s in cfg.scalings] for t in self.targets]
        )
        self.J = self.J0.copy()
        self.c: dict[Hashable, np.ndarray] = {}

    def fit(self, records: Sequence[Record]) -> None:
        """Least squares over all records (weights 1 / std of the log mean) + prior rows."""
        groups = list(dict.fromkeys(r.group for r in records))
        ng, p = len(groups), len(self.cfg.scalings)
        c = np.zeros((ng, len(self.targets)))
        for t, name in enumerate(self.targets):
            rows, rhs = [], []
            for r in records:
                y = r.obs.mean[name]
                if not (np.isfinite(y) and y > 0):
                    continue
                sd = _log_sd(r.obs, name, self.cfg.noise_floor)
                a = np.zeros(ng + p)
                a[groups.index(r.group)] = 1.0
                a[ng:] = r.x
                rows.append(a / sd)
                rhs.append(math.log(y) / sd)
            for k in range(p):
                a = np.zeros(ng + p)
                a[ng + k] = 1.0 / self.cfg.prior_sd
                rows.append(a)
                rhs.append(self.J0[t, k] / self.cfg.prior_sd)
            sol, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
            c[:, t] = sol[:ng]
            self.J[t] = sol[ng:]
        self.c = {g: c[i] for i, g in enumerate(groups)}

    def predict(self, group: Hashable, x: np.ndarray) -> np.ndarray:
        """Predicted log targets at ``x`` in ``group``."""
        return self.c[group] + self.J @ x

    def step(self, group: Hashable, x: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """The Gauss-Newton point: weighted least squares to the targets in the trust box."""
        cfg = self.cfg
        logt = np.log([cfg.targets[t] for t in self.targets])
        lo = np.maximum(x - cfg.trust, cfg.bounds[0])
        hi = np.minimum(x + cfg.trust, cfg.bounds[1])
        a = weights[:, None] * self.J
        b = weights * (logt - self.c[group])
        res = lsq_linear(a, b, bounds=(lo, hi), method="bvls")
        return np.asarray(res.x, dtype=np.float64)

    def unreachable(self, rec: Record, weights: np.ndarray) -> float:
        """RMS of the weighted log residual of ``rec`` that no scaling step can remove."""
        logt = np.log([self.cfg.targets[t] for t in self.targets])
        y = np.log([max(rec.obs.mean[t], 1e-300) for t in self.targets])
        r = weights * (logt - y)
        a = weights[:, None] * self.J
        q, _ = np.linalg.qr(a)
        perp = r - q @ (q.T @ r)
        return float(np.sqrt(np.mean(perp**2)))


def _log_sd(obs: Observation, name: str, floor: float) -> float:
    """Std of the log of an ensemble mean: (std / mean) / sqrt(n), at least ``floor``."""
    m, s = obs.mean[name], obs.std.get(name, math.nan)
    if not (np.isfinite(s) and obs.n > 1 and m > 0):
        return max(floor, 0.05)
    return max(floor, s / m / math.sqrt(obs.n))


def rel_errors(obs: Observation, targets: dict[str, float]) -> dict[str, float]:
    """Relative error of each ensemble mean against its target."""
    return {k: obs.mean[k] / v - 1.0 for k, v in targets.items()}


def _within(obs: Observation, targets: dict[str, float], tol: float) -> bool:
    errs = rel_errors(obs, targets)
    return all(np.isfinite(e) and abs(e) <= tol for e in errs.values())


def _err_norm(obs: Observation, targets: dict[str, float]) -> float:
    errs = np.array(list(rel_errors(obs, targets).values()))
    return float(np.sqrt(np.mean(errs**2))) if np.all(np.isfinite(errs)) else math.inf


class _Surface:
    """Trust-region response surface over the shape parameters (scaled to [0, 1])."""

    def __init__(self, shape: Sequence[tuple[str, float, float, float]]) -> None:
        self.lo = np.array([s[1] for s in shape])
        self.hi = np.array([s[2] for s in shape])
        self.u: list[np.ndarray] = []
        self.f: list[float] = []
        self.radius = 0.25

    def unit(self, theta: np.ndarray) -> np.ndarray:
        return (theta - self.lo) / (self.hi - self.lo)

    def natural(self, u: np.ndarray) -> np.ndarray:
        return self.lo + np.clip(u, 0.0, 1.0) * (self.hi - self.lo)

    def add(self, theta: np.ndarray, f: float) -> None:
        self.u.append(self.unit(theta))
        self.f.append(f)

    def _features(self, u: np.ndarray, quad: bool) -> np.ndarray:
        cols = [np.ones(1), u]
        if quad:
            cols.append(u**2)
        return np.concatenate(cols)

    def propose(self) -> np.ndarray:
        """Next point: the surrogate's minimiser within the trust radius of the best point."""
        u = np.array(self.u)
        f = np.array(self.f)
        d = u.shape[1]
        best = u[int(np.argmin(f))]
        if len(f) < d + 1:  # initial design: a step along each axis from the start
            k = len(f) - 1
            e = np.zeros(d)
            e[k] = self.radius if best[k] + self.radius <= 1.0 else -self.radius
            return self.natural(u[0] + e)
        quad = len(f) >= 2 * d + 1
        a = np.array([self._features(ui, quad) for ui in u])
        coef, *_ = np.linalg.lstsq(a, f, rcond=None)
        lo = np.maximum(best - self.radius, 0.0)
        hi = np.minimum(best + self.radius, 1.0)
        res = minimize(
            lambda v: float(self._features(v, quad) @ coef),
            best,
            bounds=list(zip(lo, hi, strict=True)),
            method="L-BFGS-B",
        )
        nxt = np.asarray(res.x)
        if np.min(np.linalg.norm(u - nxt, axis=1)) < 0.02:  # nothing new: shrink the region
            self.radius *= 0.5
            nxt = np.clip(best + self.radius * np.sign(nxt - best + 1e-12), 0.0, 1.0)
        return self.natural(nxt)


class _Search:
    """State of one search: the current point, the history, the model."""

    def __init__(self, cfg: SearchConfig, evaluate: Evaluate, log: Callable[[str], None]) -> None:
        self.cfg = cfg
        self.evaluate = evaluate
        self.log = log
        self.model = LogLinearModel(cfg)
        self.weights = np.ones(len(cfg.targets))
        self.x = np.zeros(len(cfg.scalings))
        self.theta = np.array([s[3] for s in cfg.shape], dtype=np.float64)
        self.records: list[Record] = []

    def run(self, level: int, phase: str) -> Record:
        cfg = self.cfg
        group = (level, tuple(np.round(self.theta, 12)))
        obs = self.evaluate(
            level,
            {s: math.exp(v) for s, v in zip(cfg.scalings, self.x, strict=True)},
            {s[0]: float(t) for s, t in zip(cfg.shape, self.theta, strict=True)},
            len(self.records),
        )
        rec = Record(len(self.records), group, level, phase, self.x.copy(), self.theta.copy(), obs)
        self.records.append(rec)
        errs = rel_errors(obs, cfg.targets)
        self.log(
            f"evaluation {rec.index} (level {level}, {phase}): "
            + ", ".join(f"{k} {100 * e:+.1f} %" for k, e in errs.items())
        )
        return rec

    def shape_stage(self, start: Record, level: int) -> None:
        """Minimise the scaling-unreachable residual over the shape parameters."""
        cfg, model, w = self.cfg, self.model, self.weights
        surf = _Surface(cfg.shape)
        surf.add(start.theta, model.unreachable(start, w))
        self.log(f"shape stage: unreachable residual {surf.f[0]:.3f} > {cfg.shape_threshold:g}")
        best_theta, best_f = start.theta.copy(), surf.f[0]
        for _ in range(cfg.shape_evals):
            self.theta = surf.propose()
            rec = self.run(level, "shape")
            f = model.unreachable(rec, w)
            surf.add(self.theta, f)
            if f < best_f:
                best_theta, best_f = self.theta.copy(), f
        self.theta = best_theta
        self.model.fit(self.records)

    def level(self, level: int) -> str:
        """Gauss-Newton steps at one level until converged or out of budget; the reason."""
        cfg = self.cfg
        shape_pending = bool(cfg.shape) and not any(r.phase == "shape" for r in self.records)
        for _k in range(cfg.max_evals[level]):
            rec = self.run(level, "scaling")
            if _within(rec.obs, cfg.targets, cfg.tol):
                return f"all targets within {100 * cfg.tol:g} %"
            self.model.fit(self.records)
            if shape_pending and self.model.unreachable(rec, self.weights) > cfg.shape_threshold:
                self.shape_stage(rec, level)
                shape_pending = False
                continue
            new = self.model.step(rec.group, self.x, self.weights)
            if np.max(np.abs(new - self.x)) < cfg.min_step:
                return "scalings converged; the rest is out of their reach"
            if len({tuple(r.x) for r in self.records}) == 1:
                # one point measured: J is the prior's alone (measured on another specimen), a
                # full step can overshoot (on a 720-disc specimen it took sigma_p from -17 % to
                # +27 % of its target): go part of the way, then refit J on two points
                new = self.x + cfg.first_step * (new - self.x)
            self.x = new
        return "evaluation budget of the level used up"


def search(
    cfg: SearchConfig, evaluate: Evaluate, log: Callable[[str], None] = lambda s: None
) -> SearchResult:
    """Run the search: Gauss-Newton on the scalings per level, the shape stage if needed.

    Each level (a specimen scale, cheapest first) starts from the best point of the level
    before; the result's ``best`` is the evaluated point of the last level closest to the
    targets (RMS of the relative errors).
    """
    st = _Search(cfg, evaluate, log)
    message = ""
    for level in range(cfg.levels):
        # a level starts where the one before stopped: at its last point within tolerance or
        # at its last (not yet evaluated) Gauss-Newton proposal
        message = st.level(level)
    final = [r for r in st.records if r.level == cfg.levels - 1] or st.records
    best = min(final, key=lambda r: _err_norm(r.obs, cfg.targets))
    st.model.fit(st.records)
    return SearchResult(
        records=st.records,
        best=best,
        jacobian=st.model.J.copy(),
        converged=_within(best.obs, cfg.targets, cfg.tol),
        message=message,
        unreachable=st.model.unreachable(best, st.weights),
    )
