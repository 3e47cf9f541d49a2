"""The ``events`` catalog as an xarray Dataset (registry ``data_schemas/variables/events.toml``)."""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from mcsflow import __version__
from mcsflow.ae.magnitude import energy_magnitude, moment_magnitude, source_type_2d
from mcsflow.ae.pipeline import LAYOUT1_NOTE, TAP_RULE_KEYS, EventResult
from mcsflow.ae.tensor import CUT_BY_RUN_END, CUT_BY_WINDOW_MAX
from mcsflow.registry import apply_attrs

SIGN_CONVENTION = (
    "M_ij = sum over every contact of every source body, taken from the source body's side, of "
    "dF_i R_j; dF = change of the force the source body exerts on the other body since just "
    "before the contact joined the event (0 for a contact formed later); contacts between two "
    "source bodies cancel; R = contact point - event centre (mean of the event's crack points); "
    "opening -> positive trace"
)
SIGN_CONVENTION_BODIES = (
    "M_ij(t) = sum over the source bodies of the change, since just before the body's first "
    "bond of the event broke, of sum over its contacts of F_i R_j; F = force the body exerts "
    "on the contact; R = contact point - event centre (mean of the event's crack points); "
    "contacts between two source bodies cancel; opening -> positive trace"
)
RULE_TEXT = {
    "shared_disc": "join an open event when sharing a source body",
    "contact": "join an open event when sharing a source body or touching one of its source bodies",
    "distance": "join an open event when sharing or touching a source body or lying within "
    "cluster_radii * R_max (crack's larger source radius) of the event centre",
}
CLOSE_RULE = (
    "; the window ends at the nominal end (max over its cracks of step + duration) unless M0 "
    "peaks there, then it is extended to the first step at which M0 falls below its running "
    "maximum, at most to the last step every crack of the event has taps for (truncated "
    "otherwise)"
)
SOURCE_TYPE = (
    "100 tr M / (|tr M| + sum |m_i - tr M / 2|): +100 isotropic opening, +50 uniaxial tensile "
    "dipole, 0 double couple, -50 uniaxial closing, -100 isotropic closing; a tensile crack in an "
    "elastic solid gives 100 (lambda + mu) / (lambda + 2 mu)"
)
WINDOW_TEXT = {
    "shear_wave": "crack duration t_d = 2 R_max / (0.5 V_s), steps = ceil(t_d / timestep)",
    "steps": "crack duration window_steps steps",
    "time": "crack duration window_time s, steps = ceil(window_time / timestep)",
}


def build_catalog(res: EventResult) -> xr.Dataset:
    """One row per event, in time order, with registry attrs and the rules in the group attrs."""
    c = res.inputs.cracks
    cl = res.clustering
    pe = res.per_event
    ne = cl.start.shape[0]
    members = pe["members"].astype(np.int64)
    mptr = pe["member_ptr"]
    count = np.diff(mptr)
    first = members[mptr[:-1]] if ne else np.zeros(0, np.int64)
    last = members[mptr[1:] - 1] if ne else np.zeros(0, np.int64)
    mode = c["mode"].astype(np.int64)
    n_t = np.bincount(cl.event, weights=(mode == 1), minlength=ne).astype(np.int64)
    n_s = np.bincount(cl.event, weights=(mode == 2), minlength=ne).astype(np.int64)
    dt = res.inputs.timestep
    start_time = c["time"][first].astype(np.float64) if ne else np.zeros(0)
    eig = pe["eig"]
    src = np.array([source_type_2d(a, b) for a, b in eig], dtype=np.float64).reshape(ne)
    if "bond_energy" in c:
        energy = np.bincount(cl.event, weights=c["bond_energy"], minlength=ne).astype(np.float64)
        energy_source = (
            "sum of cracks.bond_energy: strain energy of each broken parallel bond at failure, "
            "(Fn^2 / (kn A) + Fs^2 / (ks A) + M^2 / (kn I)) / 2, A = 2 R t, I = 2/3 R^3 t"
        )
    else:
        energy = np.full(ne, np.nan)
        energy_source = "unavailable: the cracks group has no bond_energy"
    end = pe["end_step"].astype(np.int64)
    trunc = pe["truncated"].astype(np.int8)
    steps = (end - cl.start + 1).astype(np.float64)
    if "held_den" in pe:  # body taps: share of body-steps
        denom = np.maximum(pe["held_den"].astype(np.float64), 1.0)
    else:
        denom = np.maximum(pe["n_contacts"] * steps, 1.0)
    ev = ("event",)
    data = {
        "start_step": (ev, cl.start.astype(np.int64)),
        "end_step": (ev, end),
        "nominal_end_step": (ev, cl.end.astype(np.int64)),
        "truncated": (ev, trunc),
        "start_time": (ev, start_time),
        "peak_step": (ev, pe["peak_step"].astype(np.int64)),
        "peak_time": (ev, start_time + (pe["peak_step"] - cl.start) * dt),
        "x": (ev, pe["xc"].astype(np.float64)),
        "y": (ev, pe["yc"].astype(np.float64)),
        "first_crack": (ev, first.astype(np.int64)),
        "last_crack": (ev, last.astype(np.int64)),
        "n_cracks": (ev, count.astype(np.int64)),
        "n_bodies": (ev, pe["n_bodies"].astype(np.int64)),
        "n_tensile": (ev, n_t),
        "n_shear": (ev, n_s),
        "m0": (ev, pe["m0"].astype(np.float64)),
        "mw": (ev, moment_magnitude(pe["m0"])),
        "mxx": (ev, pe["tensor"][:, 0].copy()),
        "mxy": (ev, pe["tensor"][:, 1].copy()),
        "myx": (ev, pe["tensor"][:, 2].copy()),
        "myy": (ev, pe["tensor"][:, 3].copy()),
        "m1": (ev, eig[:, 0].copy()),
        "m2": (ev, eig[:, 1].copy()),
        "source_type": (ev, src),
        "antisym_ratio": (ev, pe["antisym"].astype(np.float64)),
        "energy": (ev, energy),
        "me": (ev, energy_magnitude(energy)),
        "n_contacts": (ev, pe["n_contacts"].astype(np.int64)),
        "held_fraction": (ev, pe["held"] / denom),
        "member_start": (ev, mptr[:-1].astype(np.int64)),
        "member_count": (ev, count.astype(np.int64)),
        "member_crack": (("member",), members),
    }
    ds = xr.Dataset(data)
    cfg = res.config
    ds.attrs = {
        "ae_config": json.dumps(cfg.model_dump(mode="json"), sort_keys=True),
        "cluster_rule": f"{cfg.cluster}: {RULE_TEXT[cfg.cluster]}",
        "window_rule": f"{cfg.window}: {WINDOW_TEXT[cfg.window]}{CLOSE_RULE}",
        "window_max": int(res.inputs.window_max),
        "timestep": float(dt),
        "n_cracks_used": int(c["step"].shape[0]),
        "sign_convention": SIGN_CONVENTION_BODIES if res.inputs.body_taps else SIGN_CONVENTION,
        "source_type_rule": SOURCE_TYPE,
        "n_truncated_window_max": int(np.sum(trunc == CUT_BY_WINDOW_MAX)),
        "n_truncated_run_end": int(np.sum(trunc == CUT_BY_RUN_END)),
        "layout_note": _layout_note(res),
        "eigenvalues": "closed form of eqs 19-20 on the symmetric part (arccos clipped, "
        "mean-shifted); M0 eq 18 maximum over the window; Mw eq 21 (2/3 log10 M0 - 6)",
        "energy_source": energy_source,
        "energy_magnitude": "Me = (log10 E - 4.8) / 1.5 (Gutenberg-Richter energy relation)",
        "mcsflow_version": __version__,
        "complete": True,
    }
    return apply_attrs(ds, "events")


def _layout_note(res: EventResult) -> str:
    if res.inputs.body_taps:
        note = "store layout 3: body ids, body taps (per-body force sums at every step)"
        if res.inputs.tap_rule != "event":
            return note + "; each body tapped W_max steps after each of its cracks"
        note += (
            "; each body tapped while its crack's group of the recorded [ae] rule needed it "
            "(ae_taps attr tap_ae)"
        )
        cfg = res.config
        used = {k: getattr(cfg, k) for k in TAP_RULE_KEYS}
        if res.inputs.tap_ae and json.loads(res.inputs.tap_ae) != used:
            note += (
                "; this analysis uses other window or cluster rules, so some events may need "
                "taps that were not recorded: they are flagged truncated = 2"
            )
        return note
    if res.inputs.bodies:
        return "store layout 2: body ids and body-wide per-contact taps"
    return LAYOUT1_NOTE
