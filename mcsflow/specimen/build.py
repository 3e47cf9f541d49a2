"""Specimen genesis end to end: composition → sand PSD → crystals → packing → bonds → Dataset.

``build_specimen(study)`` runs every stage with one seeded ``numpy.random.Generator`` (same
study and seed → identical specimen) and returns a :class:`Specimen`; ``Specimen.to_dataset()``
gives the ``specimen`` group (registry attrs), ``load_specimen(path)`` reads it back from a store,
and ``build_simulation(spec, study)`` turns it into a running engine model with the bonds.
Disc order: sand discs first (Morton order of their positions), then calcite seeds grouped by
crystal.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from mcsflow.composition import Composition, composition_from_config
from mcsflow.errors import ConfigError, InputFileError
from mcsflow.materials import table_from_config
from mcsflow.specimen import bonding, crystals, morphology, packing, placement, psd, settle

if TYPE_CHECKING:
    import xarray as xr

    from mcsflow.config.study import Study

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

GROUP = "specimen"


@dataclass(slots=True)
class Specimen:
    """A packed, bonded specimen (SI units; shapes in the registry ``specimen.toml``)."""

    x: F64
    y: F64
    radius: F64
    material: npt.NDArray[np.int8]
    clump: I64
    contacts: I64
    walls: F64  # (4,) left, right, bottom, top [m]
    crystal: dict[str, npt.NDArray[Any]]
    vertex_x: F64
    vertex_y: F64
    bonds: bonding.Bonds
    psd_size: F64
    psd_target: F64
    psd_generated: F64
    composition: Composition
    sand_density: float
    calcite_density: float
    attrs: dict[str, Any] = field(default_factory=dict)

    @property
    def n_sand(self) -> int:
        """Number of sand discs."""
        return int(np.sum(self.material == 0))

    @property
    def n_seeds(self) -> int:
        """Number of calcite seed discs."""
        return int(np.sum(self.material == 1))

    @property
    def n_crystals(self) -> int:
        """Number of crystals (rigid clumps)."""
        return int(self.crystal["crystal_seed_count"].size)

    def box_area(self) -> float:
        """Area inside the vessel walls [m^2]."""
        w = self.walls
        return float((w[1] - w[0]) * (w[3] - w[2]))

    def porosity(self) -> float:
        """1 − Σ π r² / box area [1] (PFC convention, overlaps counted twice)."""
        return float(1.0 - math.pi * np.sum(self.radius**2) / self.box_area())

    def interior_porosity(self) -> float:
        """Porosity [1] of the window inset from the walls by 2 × the largest sand diameter
        (no wall boundary layer; :mod:`mcsflow.specimen.porosity`), pixel = R_min(sand) / 3."""
        from mcsflow.specimen.porosity import window_porosity

        sand = self.radius[self.material == 0]
        margin = 4.0 * float(sand.max())
        return window_porosity(
            self.x, self.y, self.radius, self.walls, margin, float(sand.min()) / 3.0
        )

    def calcite_fraction(self) -> float:
        """Seed-disc area / box area [1]."""
        r = self.radius[self.material == 1]
        return float(math.pi * np.sum(r**2) / self.box_area())

    def summary(self) -> dict[str, Any]:
        """The ``mcsflow generate --json`` summary."""
        return {
            "sand_discs": self.n_sand,
            "calcite_seeds": self.n_seeds,
            "crystals": self.n_crystals,
            "porosity": self.porosity(),
            "calcite_fraction": self.calcite_fraction(),
            "bonds": self.bonds.counts(),
            "seconds": float(self.attrs.get("seconds", float("nan"))),
        }

    # ------------------------------------------------------------------ Dataset
    def to_dataset(self) -> xr.Dataset:
        """The ``specimen`` group as an xarray Dataset with registry attrs (units, long_name)."""
        import xarray as xr

        from mcsflow.registry import apply_attrs

        b = self.bonds
        comp = self.composition
        v: dict[str, Any] = {
            "x": ("disc", self.x),
            "y": ("disc", self.y),
            "radius": ("disc", self.radius),
            "material": ("disc", self.material.astype(np.int8)),
            "clump": ("disc", self.clump.astype(np.int64)),
            "contacts": ("disc", self.contacts.astype(np.int64)),
            "vertex_x": ("vertex", self.vertex_x),
            "vertex_y": ("vertex", self.vertex_y),
            "bond_i": ("bond", b.i),
            "bond_j": ("bond", b.j),
            "bond_class": ("bond", b.bond_class.astype(np.int8)),
            "bond_gap": ("bond", b.gap),
            "bond_lambda": ("bond", b.lam),
            "bond_radius": ("bond", b.rbar),
            "bond_ten": ("bond", b.ten),
            "bond_coh": ("bond", b.coh),
            "psd_size": ("psd_row", self.psd_size),
            "psd_target": ("psd_row", self.psd_target),
            "psd_generated": ("psd_row", self.psd_generated),
            "wall_left": ((), float(self.walls[0])),
            "wall_right": ((), float(self.walls[1])),
            "wall_bottom": ((), float(self.walls[2])),
            "wall_top": ((), float(self.walls[3])),
            "porosity": ((), self.porosity()),
            "porosity_interior": ((), self.interior_porosity()),
            "calcite_fraction": ((), self.calcite_fraction()),
            "n_lab": ((), comp.n_lab),
            "pore_filling": ((), comp.pore_filling),
            "n_2d": ((), comp.n_2d),
            "target_calcite_fraction": ((), comp.calcite_fraction),
            "target_porosity": ((), comp.n_sand),
            "sand_density": ((), self.sand_density),
            "calcite_density": ((), self.calcite_density),
        }
        for k, arr in self.crystal.items():
            v[k] = ("crystal", arr)
        ds = xr.Dataset(v)
        ds.attrs.update({k: _attr(val) for k, val in self.attrs.items()})
        return apply_attrs(ds, GROUP)

    @classmethod
    def from_dataset(cls, ds: xr.Dataset) -> Specimen:
        """Inverse of :meth:`to_dataset`."""
        from mcsflow.composition import compose

        def a(name: str) -> npt.NDArray[Any]:
            return np.asarray(ds[name].values)

        crystal = {k: a(k) for k in ds.data_vars if ds[k].dims == ("crystal",)}
        bonds = bonding.Bonds(
            i=a("bond_i").astype(np.int64),
            j=a("bond_j").astype(np.int64),
            bond_class=a("bond_class").astype(np.int8),
            gap=a("bond_gap"),
            lam=a("bond_lambda"),
            rbar=a("bond_radius"),
            ten=a("bond_ten"),
            coh=a("bond_coh"),
        )
        attrs = {k: _unattr(v) for k, v in ds.attrs.items()}
        return cls(
            x=a("x"),
            y=a("y"),
            radius=a("radius"),
            material=a("material").astype(np.int8),
            clump=a("clump").astype(np.int64),
            contacts=a("contacts").astype(np.int64),
            walls=np.array(
                [float(ds[k]) for k in ("wall_left", "wall_right", "wall_bottom", "wall_top")]
            ),
            crystal=crystal,
            vertex_x=a("vertex_x"),
            vertex_y=a("vertex_y"),
            bonds=bonds,
            psd_size=a("psd_size"),
            psd_target=a("psd_target"),
            psd_generated=a("psd_generated"),
            composition=compose(float(ds["n_lab"]), float(ds["pore_filling"])),
            sand_density=float(ds["sand_density"]),
            calcite_density=float(ds["calcite_density"]),
            attrs=attrs,
        )


def _attr(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, dict | list) else v


def _unattr(v: Any) -> Any:
    if isinstance(v, str) and v[:1] in "{[":
        try:
            return json.loads(v)
        except json.JSONDecodeError:
            return v
    return v


def load_specimen(path: str | Path) -> Specimen:
    """Read the ``specimen`` group of a Zarr store written by ``mcsflow generate``."""
    import xarray as xr

    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such specimen store")
    try:
        ds = xr.open_zarr(p, group=GROUP, consolidated=False, zarr_format=3).load()
    except (FileNotFoundError, KeyError, ValueError) as err:
        raise InputFileError(f"{p}: no readable '{GROUP}' group ({err})") from None
    return Specimen.from_dataset(ds)


# ---------------------------------------------------------------------- genesis
def _same_named(cls: Any, section: Any) -> dict[str, Any]:
    """The fields of dataclass ``cls`` that the config ``section`` has under the same name."""
    keys = type(section).model_fields
    return {k: getattr(section, k) for k in cls.__dataclass_fields__ if k in keys}


def packing_params(study: Study) -> packing.PackingParams:
    """The study's ``[packing]`` section as :class:`PackingParams` (keys of the same names)."""
    return packing.PackingParams(**_same_named(packing.PackingParams, study.packing))


def settle_params(study: Study) -> settle.SettleParams:
    """The study's ``[packing]`` section as :class:`~mcsflow.specimen.settle.SettleParams`: keys
    of the same names except ``max_steps`` (from ``relax_max_steps``), ``isotropic_stress`` →
    ``stress``, the threads of ``[engine]`` and its safety factor unless ``[packing]`` sets its
    own (``packing.safety_factor``)."""
    c = study.packing
    renamed = {
        "max_steps": c.relax_max_steps,  # [packing] max_steps is the budget of stages 1-3
        "stress": c.isotropic_stress,
        "safety": study.engine.safety_factor if c.safety_factor is None else c.safety_factor,
        "threads": study.engine.threads,
    }
    return settle.SettleParams(**{**_same_named(settle.SettleParams, c), **renamed})


def build_specimen(
    study: Study,
    *,
    scale: float | None = None,
    seed: int | None = None,
    pack: bool = True,
    log: Callable[[str], None] | None = None,
) -> Specimen:
    """Generate the specimen of ``study`` (``scale``/``seed`` override the study's values).

    ``pack=False`` stops after the initial non-overlapping placement at full radii scaled by
    ``initial_radius_factor`` (for tests of the earlier stages; bonds are then near-contacts).
    ``log`` receives one line as each stage ends (what it made, its wall time); the specimen
    does not depend on it.
    """
    say = log if log is not None else (lambda msg: None)
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    geo = study.geometry
    s = geo.scale if scale is None else float(scale)
    if not 0.0 < s <= 1.0:
        raise ConfigError(f"geometry.scale: {s} is outside (0, 1]")
    width, height = geo.width * s, geo.height * s
    seed_val = study.study.seed if seed is None else int(seed)
    rng = np.random.default_rng(seed_val)
    comp = composition_from_config(study.composition)
    table = table_from_config(study.materials, study.base_dir)
    cal = study.calcite
    if comp.n_sand <= 0.0:
        raise ConfigError("composition: no porosity left after calcite filling")

    # sand radii from the PSD: Σ π R² = (1 − n_2d) A_box
    sand_psd = psd.load_psd(
        None if study.sand.psd == "default" else study.resolve_path(study.sand.psd)
    )
    sand_area = comp.sand_solid_fraction * width * height
    psd.check_box(sand_psd, width, height, sand_area)
    r_sand = psd.sample_radii(sand_psd, sand_area, rng)
    dev = psd.max_deviation(sand_psd, r_sand)
    if dev > study.sand.psd_tolerance:
        raise InputFileError(
            f"{sand_psd.source}: generated PSD deviates by {dev:.2f} % passing "
            f"(> sand.psd_tolerance = {study.sand.psd_tolerance} %); the box is too small "
            "for this PSD"
        )
    timings["psd"] = time.perf_counter() - t0
    say(f"genesis: {r_sand.size} sand discs from the PSD ({timings['psd']:.1f} s)")

    # crystals (eqs 7-13)
    t = time.perf_counter()
    cp = crystals.CrystalParams(
        cal.r_min, cal.r_max, cal.gamma, cal.n_vertices, cal.n_vertices_std, cal.axis_ratio
    )
    r_seed = cal.r_min * cal.seed_radius_factor
    cs = crystals.generate_crystals(cp, r_seed, comp.calcite_fraction, width, height, rng)
    timings["crystals"] = time.perf_counter() - t
    say(
        f"genesis: {cs.n_crystals} calcite crystals of {cs.seed_x.size} seeds "
        f"({timings['crystals']:.1f} s)"
    )

    # initial placement at reduced radii
    t = time.perf_counter()
    f = study.packing.initial_radius_factor
    seed_r = np.full(cs.seed_x.size, r_seed)
    sx, sy = placement.place_discs(r_sand * f, cs.seed_x, cs.seed_y, seed_r, width, height, rng)
    # Morton order of the sand discs: neighbours close in memory (cache-friendly kernels)
    from mcsflow.engine import spatial_order

    order = spatial_order(sx, sy, 2.0 * float(np.median(r_sand)))
    sx, sy, r_sand = sx[order], sy[order], r_sand[order]
    timings["placement"] = time.perf_counter() - t
    say(f"genesis: placed at reduced radii ({timings['placement']:.1f} s)")

    # packing (stages 1-3) on the engine, frictionless
    t = time.perf_counter()
    packer = packing.GenesisPacker(
        sx, sy, r_sand * f, study.sand.density, cs.seed_x, cs.seed_y, r_seed,
        cs.seed_crystal, cal.density, width, height, table, packing_params(study),
        threads=study.engine.threads,
    )  # fmt: skip
    if pack:
        res = packing.pack(packer, r_sand)
    else:
        res = packing.PackingResult(
            x=packer.x.copy(), y=packer.y.copy(), radius=packer.r.copy(),
            walls=packer.walls.copy(), contacts=packer.ncont.copy(), stats={"packed": False},
        )  # fmt: skip
    timings["packing"] = time.perf_counter() - t
    if pack:
        say(f"genesis: packed, radii grown to size ({timings['packing']:.1f} s)")

    ns = r_sand.size
    material = np.concatenate([np.zeros(ns, np.int8), np.ones(cs.seed_x.size, np.int8)])
    clump = np.concatenate([np.full(ns, -1, np.int64), cs.seed_crystal])
    # clump poses after packing: centre and rotation since generation
    pst = packer.state
    cxn, cyn, th = pst.clump_x.copy(), pst.clump_y.copy(), pst.clump_theta.copy()

    # stage 4: frictional relaxation on the engine, walls fixed
    if pack:
        t = time.perf_counter()
        density = np.where(material == 0, study.sand.density, cal.density).astype(np.float64)
        rel = settle.settle(
            res.x, res.y, res.radius, material.astype(np.int64), clump, density, res.walls,
            table, settle_params(study),
        )  # fmt: skip
        res.stats["relaxation"] = rel.stats
        # the relaxed state replaces the hand-off only when it reached the limits (at scale 1
        # the wall stress drifts out of the servo tolerance before it does: docs/specimen.md)
        rel.stats["kept"] = bool(rel.stats["converged"])
        if rel.stats["kept"]:
            res.x, res.y, res.contacts, res.walls = rel.x, rel.y, rel.contacts, rel.walls
            res.radius = rel.radius
            cxn, cyn, th = rel.clump_x, rel.clump_y, th + rel.clump_rotation
        box = (res.walls[1] - res.walls[0]) * (res.walls[3] - res.walls[2])
        res.stats["final"] = {
            **(rel.stats["final"] if rel.stats["kept"] else res.stats["handoff"]),
            "porosity": float(1.0 - math.pi * np.sum(res.radius**2) / box),
        }
        res.stats["converged"] = rel.stats["converged"]
        res.stats["contacts_final"] = packing.count_histogram(res.contacts[:ns])
        res.stats["floaters_left"] = int(np.sum(res.contacts[:ns] < study.packing.min_contacts))
        timings["relaxation"] = time.perf_counter() - t
        say(
            f"genesis: frictional relaxation, porosity {res.stats['final']['porosity']:.4f} "
            f"({timings['relaxation']:.1f} s)"
        )

    # bonds
    t = time.perf_counter()
    bonds = bonding.install_bonds(
        res.x, res.y, res.radius, material.astype(np.int64), clump, table,
        study.bonding.gap_ratio, study.bonding.strength_floor, rng,
    )  # fmt: skip
    timings["bonding"] = time.perf_counter() - t
    say(f"genesis: {bonds.i.size} parallel bonds ({timings['bonding']:.1f} s)")
    degree = np.bincount(np.concatenate([bonds.i, bonds.j]), minlength=res.x.size)[:ns]
    res.stats["bonds_per_sand_disc"] = packing.count_histogram(degree)

    # crystal table: morphology of the polygons (moved rigidly with their clumps) + baseline
    polys = cs.polygons
    counts = cs.seed_counts()
    start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    # clump centre before packing = mean seed position at generation
    cx0 = np.bincount(cs.seed_crystal, cs.seed_x, minlength=cs.n_crystals) / counts
    cy0 = np.bincount(cs.seed_crystal, cs.seed_y, minlength=cs.n_crystals) / counts
    vmask = np.arange(polys.vx.shape[1])[None, :] < polys.count[:, None]
    c, sn = np.cos(th)[:, None], np.sin(th)[:, None]
    dx, dy = polys.vx - cx0[:, None], polys.vy - cy0[:, None]
    vx = cxn[:, None] + dx * c - dy * sn
    vy = cyn[:, None] + dx * sn + dy * c
    morph = morphology.crystal_morphology(polys)
    base = morphology.baseline_morphology(polys)
    vcount = polys.count.astype(np.int64)
    vstart = np.concatenate([[0], np.cumsum(vcount)[:-1]]).astype(np.int64)
    seed_area = math.pi * r_seed**2
    crystal = {
        "crystal_x": cxn.copy(),
        "crystal_y": cyn.copy(),
        "crystal_rotation": (polys.rotation + th).astype(np.float64),
        "crystal_seed_start": ns + start,
        "crystal_seed_count": counts,
        "crystal_vertex_start": vstart,
        "crystal_vertex_count": vcount,
        "crystal_body_radius": polys.body_radius,
        "crystal_inner_radius": polys.inner,
        "crystal_outer_radius": polys.outer,
        "crystal_axis_ratio": polys.axis_ratio,
        "crystal_seed_eq_radius": np.sqrt(counts * seed_area / math.pi),
        "eq_radius": morph.eq_radius,
        "aspect_ratio": morph.aspect_ratio,
        "circularity": morph.circularity,
        "convexity": morph.convexity,
        "baseline_eq_radius": base.eq_radius,
        "baseline_aspect_ratio": base.aspect_ratio,
        "baseline_circularity": base.circularity,
        "baseline_convexity": base.convexity,
    }
    seconds = time.perf_counter() - t0
    attrs: dict[str, Any] = {
        "seed": seed_val,
        "scale": s,
        "width": width,
        "height": height,
        "thickness": geo.thickness,
        "seed_radius": r_seed,
        "psd_source": sand_psd.source,
        "psd_max_deviation": dev,
        "target_seeds": cs.target_seeds,
        "polygons_drawn": cs.polygons_drawn,
        "initial_radius_factor": f,
        "packing": res.stats,
        "morphology": morph.summary(),
        "baseline_morphology": base.summary(),
        "timings": timings,
        "seconds": seconds,
        "genesis_engine": (
            "mcsflow.engine: frictionless stages 1-3 (mcsflow.specimen.packing), then "
            "frictional relaxation (mcsflow.specimen.settle)"
        ),
    }
    return Specimen(
        x=res.x,
        y=res.y,
        radius=res.radius,
        material=material,
        clump=clump,
        contacts=res.contacts,
        walls=res.walls,
        crystal=crystal,
        vertex_x=vx[vmask],
        vertex_y=vy[vmask],
        bonds=bonds,
        psd_size=sand_psd.size.copy(),
        psd_target=sand_psd.passing.copy(),
        psd_generated=psd.passing_curve(sand_psd, res.radius[:ns]),
        composition=comp,
        sand_density=study.sand.density,
        calcite_density=cal.density,
        attrs=attrs,
    )


# ---------------------------------------------------------------------- engine hand-off
def to_engine_state(spec: Specimen) -> Any:
    """The specimen as an engine :class:`~mcsflow.engine.DemState` with the four vessel walls
    (ids 0 left, 1 right, 2 bottom, 3 top; frictionless by the ``wall`` class). Bonds are
    installed by :func:`build_simulation` (the engine computes k̄_n, k̄_s from the table)."""
    from mcsflow.engine import DemState

    density = np.where(spec.material == 0, spec.sand_density, spec.calcite_density)
    st = DemState.from_arrays(
        spec.x, spec.y, spec.radius, density, spec.material.astype(np.int64), spec.clump
    )
    xl, xr, yb, yt = (float(v) for v in spec.walls)
    st.add_wall(xl, yb, xl, yt)  # left
    st.add_wall(xr, yt, xr, yb)  # right
    st.add_wall(xr, yb, xl, yb)  # bottom
    st.add_wall(xl, yt, xr, yt)  # top
    return st


def build_simulation(spec: Specimen, study: Study) -> Any:
    """A :class:`~mcsflow.engine.Simulation` of the specimen with its bonds installed, using the
    study's materials and engine settings (damping from ``engine``)."""
    from mcsflow.engine import Simulation

    table = table_from_config(study.materials, study.base_dir)
    eng = study.engine
    sim = Simulation(
        to_engine_state(spec),
        table,
        damping=eng.alpha,
        dt=eng.timestep,
        safety=eng.safety_factor,
        threads=eng.threads,
        window_max=study.output.ae_window_max,
    )
    b = spec.bonds
    sim.install_bonds(
        b.i, b.j, b.lam, b.ten, b.coh,
        phi=study.bonding.friction_angle, beta=study.bonding.moment_factor,
    )  # fmt: skip
    return sim
